"""edge-eval: accuracy of the edge runtime (onnxruntime, not torch) on a labelled folder.

    edge-eval ../shared/crdld/val --out runs/eval-val [--categories cats.json] [--mode both] [--baseline]

DATA_DIR holds ``image/`` and ``label/`` (CRDLD layout: white row lines on black). Each image
runs through ``edge.pipeline.Pipeline`` exactly as the daemon runs frames. CRDLD images are
16:9 camera frames squashed to 512x512, so ``--aspect 16:9`` (default) first restores the
camera's aspect (910x512) and the pipeline then tiles it (two 512x512 tiles) or squashes it back
(one tile), as a live frame would be; the predicted mask and rows are mapped back to the
label's square frame for scoring. Metrics (``lab.metrics``) are computed at ``--size`` (512).
``--aspect auto`` (the default) does that for square images only and runs any other image at its
own aspect (a folder of 4:3 or 16:9 frames at their own size); ``--aspect 16:9`` forces the
restore for every image, ``--aspect none`` runs every image square.

Writes to ``--out``: ``metrics.json`` (every table), ``per_image.jsonl``, ``report.md``,
``overlays_worst.png`` / ``overlays_best.png`` (prediction, rows, ground truth) and
``errors.png`` (error distributions). ``--categories FILE``: JSON ``{image name: [category, ...]}``
as in the paper's Table I; adds one table per category.

DATA_DIR may also be an MCAP recording (``edge-daemon --record``): its camera frames are scored
against the rows recorded with them (``/croprow/rows``, drawn as labels the CRDLD way), i.e.
"does this model / config see the rows the robot saw on the day" (edge.record.mcap_eval_items).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import NoReturn

import cv2
import numpy as np
from tqdm import tqdm

from edge.config import Config, ConfigError, load_config
from edge.inference import ModelError, RowModel
from edge.pipeline import Pipeline
from edge.process import run_command
from edge.rows import Row, extract_rows
from edge.source import Frame
from export.data import list_labelled
from lab import metrics
from lab.baseline import exg_otsu_mask
from lab.labels import binary_label
from lab.plotting import pyplot_or_none

log = logging.getLogger("edge.eval")

#: columns of the printed tables: (key in the aggregate, header, format)
COLUMNS = [
    ("accuracy", "acc", "{:.3f}"),
    ("iou", "IoU", "{:.3f}"),
    ("angle_error_deg", "angle err (deg)", "{:.2f}"),
    ("angle_defined_share", "angle cov", "{:.2f}"),
    ("crda", "CRDA", "{:.3f}"),
    ("row_precision", "row P", "{:.3f}"),
    ("row_recall", "row R", "{:.3f}"),
    ("centre_hit_rate", "centre hit", "{:.3f}"),
    ("centre_angle_err_deg", "centre angle (deg)", "{:.2f}"),
    ("centre_x_err_px", "centre x (px)", "{:.1f}"),
]


def fixture_items(data_dir: Path) -> tuple[list[tuple[Path, np.ndarray | None]], dict[str, list[str]], float]:
    """A rendered fixtures folder (``ground_truth.json`` + frames, see lab.render) as labelled items.

    Labels are drawn from the ground-truth row polylines the way CRDLD draws them: white lines
    about 1.4 % of the image height wide (7 px at 512). Categories are the drive's segments and
    crops (e.g. ``straight``, ``weeds_shadows``, ``curved_left``, ``crop:lettuce``). Also returns
    the frames' aspect ratio (w / h).
    """
    gt = json.loads((data_dir / "ground_truth.json").read_text())
    w, h = gt["image_size"]
    width = max(2, round(h * 7 / 512))
    items, cats = [], {}
    for fr in gt["frames"]:
        lab = np.zeros((h, w), np.uint8)
        for row in fr["rows"]:
            pts = np.round(np.asarray(row["points"], np.float64)).astype(np.int32)
            if len(pts) >= 2:
                cv2.polylines(lab, [pts], False, 255, width, cv2.LINE_AA)
        path = data_dir / fr["file"]
        items.append((path, lab))
        cats[path.name] = [fr.get("segment", "all"), f"crop:{fr.get('field', {}).get('crop', 'unknown')}"]
    return items, cats, w / h


#: ``--aspect auto``: a square image is a 16:9 frame squashed the CRDLD way; any other runs at its own aspect
AUTO = "auto"
CRDLD_ASPECT = 16 / 9
_OWN = object()  # Evaluator.predict: the evaluator's own aspect


def parse_aspect(text: str) -> float | str | None:
    """'16:9' -> 1.777..; 'none' or '1:1' -> None (keep the image as it is); 'auto' -> ``AUTO``.

    Raises ``argparse.ArgumentTypeError`` (one line) for anything else.
    """
    t = text.strip().lower()
    if t in ("none", "keep", "1:1"):
        return None
    if t == AUTO:
        return AUTO
    try:
        a, b = (float(v) for v in t.split(":"))
    except ValueError:
        a = b = float("nan")
    if not (np.isfinite(a) and np.isfinite(b) and a > 0 and b > 0):
        raise argparse.ArgumentTypeError(f"{text!r}: expected W:H (e.g. 16:9), 'auto' or 'none'")
    return a / b


def image_aspect(aspect: float | str | None, width: int, height: int) -> float | None:
    """The aspect an image of ``width`` x ``height`` px is run at: ``aspect`` itself, or for ``AUTO``
    16:9 when the image is square (CRDLD's squashed frames) and the image's own w / h otherwise."""
    if aspect != AUTO:
        return aspect
    return CRDLD_ASPECT if width == height else width / height


#: appearance changes for the "other fields" check: (H, W, 3) BGR uint8 -> same
TRANSFORMS = {
    "none": lambda im: im,
    "grey": lambda im: cv2.cvtColor(cv2.cvtColor(im, cv2.COLOR_BGR2GRAY), cv2.COLOR_GRAY2BGR),
    "hue+30": lambda im: _hue(im, 15),     # OpenCV hue units are 2 degrees
    "hue-30": lambda im: _hue(im, -15),
    "dark": lambda im: (im.astype(np.float32) * 0.45).astype(np.uint8),
    "blur": lambda im: cv2.GaussianBlur(im, (7, 7), 0),
}


def _hue(im: np.ndarray, shift: int) -> np.ndarray:
    hsv = cv2.cvtColor(im, cv2.COLOR_BGR2HSV)
    hsv[..., 0] = ((hsv[..., 0].astype(np.int16) + shift) % 180).astype(np.uint8)
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)


def _scale_rows(rows: list[Row], sx: float, sy: float) -> list[Row]:
    return [r.scaled(sx, sy) for r in rows]


class Evaluator:
    """Runs the methods (pipeline modes and the classical baseline) on one image at a time."""

    def __init__(self, cfg: Config, modes: list[str], baseline: bool, size: int, aspect: float | None) -> None:
        self.size, self.aspect = size, aspect
        model = RowModel.from_config(cfg.model)
        self.model_info = model.info
        self.pipelines: dict[str, Pipeline] = {}
        for mode in modes:
            c = cfg.model_copy(deep=True)
            c.tiling.mode = mode
            self.pipelines[mode] = Pipeline(c, model=model)
        self.threshold = next(iter(self.pipelines.values())).threshold
        self.baseline = baseline
        self.rows_cfg = cfg.rows

    def methods(self) -> list[str]:
        return [f"unet-{m}" for m in self.pipelines] + (["exg-otsu-hough"] if self.baseline else [])

    def predict(self, bgr: np.ndarray, aspect: float | None | object = _OWN
                ) -> dict[str, tuple[np.ndarray, list[Row], float]]:
        """image (size x size BGR) -> {method: (prob mask at size x size, rows in its px, threshold)}.
        ``aspect``: w / h the image is restored to before the pipeline (None: run it square); the
        default uses the evaluator's own."""
        s = self.size
        out = {}
        frame_img = bgr
        aspect = self.aspect if aspect is _OWN else aspect
        if aspect is not None:
            frame_img = cv2.resize(bgr, (round(s * aspect), s), interpolation=cv2.INTER_LINEAR)
        fh, fw = frame_img.shape[:2]
        for mode, pipe in self.pipelines.items():
            pipe.reset()  # each image on its own: no steering state, no rows followed from the last image
            res = pipe.process(Frame(seq=0, stamp_ns=0, bgr=frame_img, depth=None, intrinsics=None, name="eval"))
            prob = cv2.resize(res.mask, (s, s), interpolation=cv2.INTER_LINEAR)
            out[f"unet-{mode}"] = (prob, _scale_rows(res.rows, s / fw, s / fh), pipe.threshold)
        if self.baseline:
            veg = exg_otsu_mask(bgr)
            out["exg-otsu-hough"] = (veg.astype(np.float32) / 255.0, extract_rows(veg, self.rows_cfg), 0.5)
        return out


def _format_table(title: str, table: dict[str, dict]) -> str:
    head = "| method | n | " + " | ".join(h for _, h, _ in COLUMNS) + " |"
    sep = "|" + "---|" * (len(COLUMNS) + 2)
    lines = [f"### {title}", "", head, sep]
    for method, agg in table.items():
        cells = []
        for key, _, fmt in COLUMNS:
            v = agg.get(key)
            cells.append("n/a" if v is None or (isinstance(v, float) and np.isnan(v)) else fmt.format(v))
        lines.append(f"| {method} | {agg.get('n_images', 0)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _overlay(bgr: np.ndarray, prob: np.ndarray, rows: list[Row], gt_rows: list[Row], threshold: float) -> np.ndarray:
    """Prediction (red tint), rows (yellow polylines), ground-truth rows (green polylines)."""
    o = bgr.copy()
    m = prob >= threshold
    o[m] = (0.5 * o[m] + 0.5 * np.array([0, 0, 255])).astype(np.uint8)
    for r in gt_rows:
        cv2.polylines(o, [np.round(r.points).astype(np.int32)], False, (0, 255, 0), 2, cv2.LINE_AA)
    for r in rows:
        cv2.polylines(o, [np.round(r.points).astype(np.int32)], False, (0, 255, 255), 2, cv2.LINE_AA)
    return o


def _grid(tiles: list[np.ndarray], labels: list[str], cols: int = 4, side: int = 256) -> np.ndarray:
    cells = []
    for t, lab in zip(tiles, labels, strict=True):
        c = cv2.resize(t, (side, side))
        cv2.putText(c, lab, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
        cells.append(c)
    while len(cells) % cols:
        cells.append(np.zeros((side, side, 3), np.uint8))
    return np.vstack([np.hstack(cells[i:i + cols]) for i in range(0, len(cells), cols)])


def _plot_errors(per_image: list[dict], methods: list[str], path: Path) -> bool:
    plt = pyplot_or_none(path)
    if plt is None:
        return False
    keys = [("crda", "CRDA"), ("angle_error_deg", "paper angle error (deg)"),
            ("centre_angle_err_deg", "centre-row angle error (deg)"), ("centre_x_err_px", "centre-row x error (px)")]
    fig, axes = plt.subplots(1, len(keys), figsize=(4 * len(keys), 3.2))
    for ax, (k, title) in zip(axes, keys, strict=True):
        for meth in methods:
            vals = [r["metrics"][meth].get(k) for r in per_image]
            vals = [v for v in vals if v is not None and np.isfinite(v)]
            if vals:
                ax.hist(vals, bins=30, alpha=0.5, label=meth)
        ax.set_title(title)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


def run(data_dir: Path, out_dir: Path, cfg: Config, modes: list[str], baseline: bool, categories: dict[str, list[str]] | None,
        size: int = 512, aspect: float | str | None = AUTO, limit: int | None = None, progress: bool = True,
        n_overlays: int = 8, transform: str = "none") -> dict:
    if data_dir.suffix.lower() == ".mcap":
        from edge.record import mcap_eval_items

        mc_items, aspect = mcap_eval_items(data_dir)  # scored against the recorded rows
        items = mc_items[:limit]
    elif (data_dir / "ground_truth.json").is_file() and not (data_dir / "image").is_dir():
        fx_items, fx_cats, aspect = fixture_items(data_dir)  # scored squashed like CRDLD, run at the frame's aspect
        items = fx_items[:limit]
        categories = categories or fx_cats
    else:
        items = list_labelled(data_dir)[:limit]
    ev = Evaluator(cfg, modes, baseline, size, None if aspect == AUTO else aspect)
    used: set[float | None] = set()  # the aspects images were run at
    methods = ev.methods()
    per_image: list[dict] = []
    results: dict[str, list] = {m: [] for m in methods}
    failed: list[dict] = []
    keep: list[tuple[float, str, np.ndarray]] = []
    for img_path, lab_path in tqdm(items, desc="edge-eval", disable=not progress, file=sys.stderr):
        bgr = img_path.load() if hasattr(img_path, "load") else cv2.imread(str(img_path), cv2.IMREAD_COLOR)
        if isinstance(lab_path, np.ndarray):
            lab, lab_path = lab_path, img_path
        else:
            lab = cv2.imread(str(lab_path), cv2.IMREAD_GRAYSCALE) if lab_path else None
        if bgr is None or lab is None:
            why = "unreadable image" if bgr is None else ("no label" if lab_path is None else "unreadable label")
            print(f"edge-eval: {img_path if bgr is None or lab_path is None else lab_path}: {why}, skipped", file=sys.stderr)
            failed.append({"image": img_path.name, "reason": why})
            continue
        run_aspect = image_aspect(aspect, bgr.shape[1], bgr.shape[0])
        used.add(None if run_aspect is None else round(run_aspect, 3))
        bgr = cv2.resize(bgr, (size, size), interpolation=cv2.INTER_AREA) if bgr.shape[:2] != (size, size) else bgr
        bgr = TRANSFORMS[transform](bgr)
        gt = binary_label(lab, (size, size))
        gt_rows = metrics.gt_rows_from_label(gt)
        preds = ev.predict(bgr, run_aspect)
        rec = {"image": img_path.name, "categories": (categories or {}).get(img_path.name, []), "metrics": {}}
        for meth, (prob, rows, thr) in preds.items():
            m = metrics.image_metrics(prob, gt, threshold=thr, pred_rows=rows, gt_rows=gt_rows, name=img_path.name)
            results[meth].append(m)
            rec["metrics"][meth] = m.as_dict()
        per_image.append(rec)
        first = methods[0]
        prob, rows, thr = preds[first]
        score = rec["metrics"][first].get("crda")
        score = -1.0 if score is None or not np.isfinite(score) else float(score)
        keep.append((score, img_path.name, _overlay(bgr, prob, rows, gt_rows, thr)))
        keep.sort(key=lambda t: t[0])
        if len(keep) > 2 * n_overlays:
            keep = keep[:n_overlays] + keep[-n_overlays:]

    tables: dict[str, dict[str, dict]] = {"all": {m: metrics.aggregate(results[m]) for m in methods}}
    if categories:
        cats = sorted({c for r in per_image for c in r["categories"]})
        for c in cats:
            idx = [i for i, r in enumerate(per_image) if c in r["categories"]]
            tables[c] = {m: metrics.aggregate([results[m][i] for i in idx]) for m in methods}
    out_dir.mkdir(parents=True, exist_ok=True)
    aspects_run = sorted(used, key=lambda v: -1.0 if v is None else v)
    summary = {
        "data": str(data_dir), "images": len(per_image), "failed": failed, "size": size,
        "aspect": aspect, "aspects_run": aspects_run, "transform": transform, "model": {"name": ev.model_info.name, "path": str(ev.model_info.path), "sha256": ev.model_info.sha256,
                                    "threshold": ev.threshold}, "rows": ev.rows_cfg.model_dump(), "tables": tables,
        "notes": "angle error: the paper's text definition in true degrees (not /10); IoU and accuracy: hard masks at "
                 "the model threshold (not soft IoU); angle cov (angle_defined_share): share of images where it is defined.",
    }
    (out_dir / "metrics.json").write_text(json.dumps(summary, indent=2, default=float) + "\n")
    with open(out_dir / "per_image.jsonl", "w") as f:
        for r in per_image:
            f.write(json.dumps(r, default=float) + "\n")
    worst = keep[:n_overlays]
    best = keep[-n_overlays:][::-1]
    if worst:
        cv2.imwrite(str(out_dir / "overlays_worst.png"), _grid([t[2] for t in worst], [f"{t[1]} crda {t[0]:.2f}" for t in worst]))
        cv2.imwrite(str(out_dir / "overlays_best.png"), _grid([t[2] for t in best], [f"{t[1]} crda {t[0]:.2f}" for t in best]))
    plotted = _plot_errors(per_image, methods, out_dir / "errors.png") if per_image else False
    md = [f"# edge-eval: {data_dir}", "",
          f"Model `{ev.model_info.name}` (`{ev.model_info.path.name}`, sha256 {ev.model_info.sha256}), threshold {ev.threshold:.2f}; "
          f"{len(per_image)} images ({len(failed)} skipped); metrics at {size}x{size}; aspect restored before the pipeline: "
          f"{_aspect_text(aspect, aspects_run)}; appearance transform: {transform}.", "", summary["notes"], ""]
    for title, table in tables.items():
        md.append(_format_table(title, table))
    md += ["Overlays: prediction red, predicted rows yellow, ground-truth rows green.", "",
           "![worst](overlays_worst.png)", "", "![best](overlays_best.png)", ""]
    if plotted:
        md += ["![errors](errors.png)", ""]
    (out_dir / "report.md").write_text("\n".join(md))
    print("\n".join(_format_table(t, tab) for t, tab in tables.items()))
    print(f"wrote {out_dir}/report.md, metrics.json, per_image.jsonl, overlays and plots", file=sys.stderr)
    return summary


def _aspect_text(aspect: float | str | None, aspects_run: list[float | None]) -> str:
    """The report's words for the aspect the images were run at (``aspects_run``: sorted, None first)."""
    shown = ", ".join("none" if v is None else f"{v:.3f}" for v in aspects_run)
    if aspect == AUTO:
        return f"auto (16:9 for square images, else the image's own: {shown or 'no image'})"
    return "none" if aspect is None else f"{aspect:.3f}"


def config_from_args(a: argparse.Namespace) -> Config:
    """The runtime config of a lab command: ``--config`` (TOML, optional) with ``--model`` and
    ``--threads`` applied on top. Raises ConfigError for a bad file or value."""
    over: dict = {}
    if a.model:
        over.setdefault("model", {})["path"] = str(a.model)
    if a.threads:
        over.setdefault("model", {})["threads"] = a.threads
    return load_config(a.config, overrides=over)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else list(argv)
    if "--suite" in args:  # the robustness suite: edge-eval --suite DATA_DIR [edge-suite options]
        from lab.suite import main as suite_main

        return suite_main([x for x in args if x != "--suite"])
    ap = argparse.ArgumentParser(prog="edge-eval", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="edge-eval --suite DATA_DIR [...]: the robustness suite (see edge-suite --help)")
    ap.add_argument("data_dir", type=Path, help="folder with image/ and label/, a fixtures folder, or an MCAP recording")
    ap.add_argument("--out", type=Path, default=Path("runs/eval"))
    ap.add_argument("--categories", type=Path, help="JSON {image name: [category, ...]}")
    ap.add_argument("--model", type=Path, help="ONNX model (default: the shipped INT8 model)")
    ap.add_argument("--config", type=Path)
    ap.add_argument("--mode", choices=["tiles", "squash", "both"], default="both")
    ap.add_argument("--no-baseline", action="store_true", help="skip the excess-green + Otsu + Hough baseline")
    ap.add_argument("--aspect", type=parse_aspect, default=AUTO,
                    help="W:H to restore before the pipeline; auto (default): 16:9 for square images (CRDLD's squashed "
                         "frames), the image's own aspect for any other; none: run every image square")
    ap.add_argument("--size", type=int, default=512, help="square size metrics are computed at, px")
    ap.add_argument("--limit", type=int)
    ap.add_argument("--transform", choices=sorted(TRANSFORMS), default="none",
                    help="appearance change applied to every image first (robustness to other fields and cameras)")
    ap.add_argument("--threads", type=int)
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(args)
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
    try:
        cfg = config_from_args(a)
        cats = None
        if a.categories:
            try:
                cats = json.loads(a.categories.read_text())
            except (OSError, json.JSONDecodeError) as e:
                print(f"edge-eval: {a.categories}: cannot read categories: {e}", file=sys.stderr)
                return 2
            if not isinstance(cats, dict) or not all(isinstance(v, list) for v in cats.values()):
                print(f"edge-eval: {a.categories}: expected {{image name: [category, ...]}}", file=sys.stderr)
                return 2
        modes = ["tiles", "squash"] if a.mode == "both" else [a.mode]
        try:  # fail before the run, not after it
            a.out.mkdir(parents=True, exist_ok=True)
            (a.out / ".write-test").write_text("")
            (a.out / ".write-test").unlink()
        except OSError as e:
            print(f"edge-eval: {a.out}: cannot write the report there: {e.strerror or e}", file=sys.stderr)
            return 2
        run(a.data_dir, a.out, cfg, modes, not a.no_baseline, cats, size=a.size, aspect=a.aspect,
            limit=a.limit, progress=not a.no_progress, transform=a.transform)
    except (ConfigError, ModelError, FileNotFoundError) as e:
        print(f"edge-eval: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # e.g. the disk filled up while writing the report
        print(f"edge-eval: {e.filename or a.out}: {e.strerror or e}", file=sys.stderr)
        return 2
    return 0


def cli() -> NoReturn:
    """``edge-eval``: :func:`main`, leaving through :func:`edge.process.run_command` (a thread still
    inside OpenCV at exit cannot abort the process; Ctrl-C is one line and status 130)."""
    run_command(main, "edge-eval")


if __name__ == "__main__":
    cli()
