"""Row prior off vs on from cached model masks (the model runs once per image; the row stage per setting).

    python runs/prior_eval.py cache DATA_DIR CACHE.npz [--limit N]   # masks exactly as edge-eval makes them
    python runs/prior_eval.py cache DATA_DIR CACHE.npz --condition height-1.5m   # ... as edge-suite makes them
    python runs/prior_eval.py score CACHE.npz [--set rows.row_prior=true ...]

Scoring mirrors ``edge-eval --mode tiles --no-baseline`` (Pipeline.rows, the quality gate, rows scaled to
the 512 x 512 label frame, lab.metrics); the reported tables come from edge-eval itself.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
from steady_heap import steady_heap

from edge.config import Config
from edge.pipeline import Pipeline
from export.conditions import CONDITIONS
from export.data import list_labelled
from lab import metrics
from lab.baseline import exg_otsu_mask
from lab.evaluate import TRANSFORMS, fixture_items
from lab.suite import apply_condition


def cache(data_dir: Path, out: Path, limit: int | None, exg: bool = False, transform: str = "none",
          condition: str | None = None, oracle: bool = False, model: Path | None = None) -> None:
    """Masks of ``data_dir``'s images (the shipped model's, or ``model``'s) and their labels, with the
    model's threshold, in ``out``."""
    cfg = Config()
    if model is not None:
        cfg.model.path = model
    cfg.tiling.mode = "tiles"
    pipe = Pipeline(cfg)
    s = 512
    if (data_dir / "ground_truth.json").is_file() and not (data_dir / "image").is_dir():
        items, _, aspect = fixture_items(data_dir)
    else:
        items, aspect = list_labelled(data_dir), 16 / 9
    items = items[:limit]
    masks, gts, verdicts, names = [], [], [], []
    for img_path, lab in items:
        bgr = cv2.imread(str(img_path), cv2.IMREAD_COLOR)
        if not isinstance(lab, np.ndarray):
            lab = cv2.imread(str(lab), cv2.IMREAD_GRAYSCALE)
        bgr = cv2.resize(bgr, (s, s), interpolation=cv2.INTER_AREA) if bgr.shape[:2] != (s, s) else bgr
        bgr = TRANSFORMS[transform](bgr)
        gt = (cv2.resize(lab, (s, s), interpolation=cv2.INTER_LINEAR) > 127).astype(np.uint8)
        if condition:  # a suite condition (appearance or mount: image and label move together), as edge-suite
            bgr, gt = apply_condition(CONDITIONS[condition], bgr, gt, len(masks))
        frame = cv2.resize(bgr, (round(s * aspect), s), interpolation=cv2.INTER_LINEAR)
        from edge.evidence import frame_quality
        verdicts.append(frame_quality(frame, cfg.quality).verdict == "no_rows")
        if oracle:  # the label itself as the mask (blurred 1 px, peak 1): the row stage's ceiling
            ww, wh = pipe.work_size(frame.shape[1], frame.shape[0])
            lm = cv2.resize(cv2.resize(gt.astype(np.float32), (frame.shape[1], s)), (ww, wh), interpolation=cv2.INTER_AREA)
            lm = cv2.GaussianBlur(lm, (0, 0), 1.0)
            masks.append(np.clip(lm / max(float(lm.max()), 1e-6), 0, 1).astype(np.float16))
            verdicts[-1] = False
        elif exg:  # a vegetation mask (classical excess green + Otsu) instead of the model's row mask
            ww, wh = pipe.work_size(frame.shape[1], frame.shape[0])
            veg = exg_otsu_mask(frame).astype(np.float32) / 255.0
            masks.append(cv2.resize(veg, (ww, wh), interpolation=cv2.INTER_AREA).astype(np.float16))
        else:
            masks.append(pipe.mask(frame).astype(np.float16))
        gts.append(np.packbits(gt))
        names.append(img_path.name)
    np.savez_compressed(out, masks=np.stack(masks), gts=np.stack(gts), no_rows=np.array(verdicts),
                        names=np.array(names), frame_w=round(s * aspect), size=s, threshold=pipe.threshold)
    print(f"{out}: {len(masks)} masks {masks[0].shape}")


def score(path: Path, sets: list[str], verbose: bool = False,
          factor: Callable[[np.ndarray], float] | None = None, quiet: bool = False) -> dict:
    """Aggregate metrics of the cached masks at the settings ``sets`` (``section.key=value``, e.g.
    ``model.threshold=0.5``); with ``factor``, each mask's rows are found at the threshold times
    factor(mask) (the probability metrics stay at the threshold); ``quiet``: no summary line."""
    z = np.load(path)
    cfg = Config()
    for kv in sets:
        k, v = kv.split("=")
        sec, key = k.split(".")
        cur = getattr(getattr(cfg, sec), key)
        val = v.lower() == "true" if isinstance(cur, bool) else (float(v) if cur is None else type(cur)(v))
        setattr(getattr(cfg, sec), key, val)
    pipe = Pipeline(cfg)
    s, fw = int(z["size"]), int(z["frame_w"])
    res, t_rows = [], 0.0
    for i in range(len(z["masks"])):
        m = z["masks"][i].astype(np.float32)
        gt = np.unpackbits(z["gts"][i])[: s * s].reshape(s, s)
        base = pipe.threshold
        if factor is not None:
            pipe.threshold = base * factor(m)
        t0 = time.perf_counter()
        rows = pipe.rows(m, (fw, s))
        t_rows += time.perf_counter() - t0
        pipe.threshold = base
        if z["no_rows"][i]:
            rows = []
        rows = [r.scaled(s / fw, 1.0) for r in rows]
        prob = cv2.resize(m, (s, s), interpolation=cv2.INTER_LINEAR)
        im = metrics.image_metrics(prob, gt, threshold=pipe.threshold, pred_rows=rows,
                                   gt_rows=metrics.gt_rows_from_label(gt), name=str(z["names"][i]))
        res.append(im)
        if verbose:
            print(i, z["names"][i], im.n_gt_rows, im.n_pred_rows, im.crda, im.row_precision, im.row_recall, im.centre_hit)
    agg = metrics.aggregate(res)
    if quiet:
        return agg
    print(f"{path.name} {' '.join(sets) or 'default'}: n {agg['n_images']} CRDA {agg['crda']:.3f} "
          f"P {agg['row_precision']:.3f} R {agg['row_recall']:.3f} hit {agg['centre_hit_rate']:.3f} "
          f"ang {agg['centre_angle_err_deg']:.2f} rows {1e3 * t_rows / len(res):.1f} ms/img")
    return agg


def metrics_line(g: dict) -> str:
    """CRDA, row P / R, centre hit and centre angle of ``score``'s aggregate, 4 decimals."""
    return (f"CRDA {g['crda']:.4f} P {g['row_precision']:.4f} R {g['row_recall']:.4f} "
            f"hit {g['centre_hit_rate']:.4f} ang {g['centre_angle_err_deg']:.4f}")


def main() -> int:
    steady_heap()  # the row stage's ms/img as inside the pipeline (runs/steady_heap.py)
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("cache")
    c.add_argument("data_dir", type=Path)
    c.add_argument("out", type=Path)
    c.add_argument("--limit", type=int)
    c.add_argument("--transform", default="none", choices=sorted(TRANSFORMS), help="as edge-eval --transform")
    c.add_argument("--exg", action="store_true", help="cache the classical vegetation mask instead of the model's")
    c.add_argument("--oracle", action="store_true", help="cache the label itself as the mask (the row stage's ceiling)")
    c.add_argument("--condition", choices=sorted(CONDITIONS), help="a robustness-suite condition, as edge-suite applies it")
    c.add_argument("--model", type=Path, help="an ONNX model with its card beside it (default: the shipped one)")
    sc = sub.add_parser("score")
    sc.add_argument("caches", type=Path, nargs="+")
    sc.add_argument("--set", nargs="*", default=[])
    sc.add_argument("-v", action="store_true")
    a = ap.parse_args()
    if a.cmd == "cache":
        cache(a.data_dir, a.out, a.limit, a.exg, a.transform, a.condition, a.oracle, a.model)
    else:
        for p in a.caches:
            score(p, a.set, a.v)
    return 0


if __name__ == "__main__":
    sys.exit(main())
