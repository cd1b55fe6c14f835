"""edge-suite (also ``edge-eval --suite``): the model and the classical baseline under named field conditions.

    edge-suite ../shared/crdld/val --out runs/suite-shipped --limit 40 [--model M.onnx] [--rendered 20]

Every condition is deterministic (``export.conditions.CONDITIONS``: image index -> the same instance
on every run) or a rendered set (``lab.render_set``: seed -> the same frames):

* ``clean``: the val images as they are (the reference row of the table);
* appearance (hard sun, low light, white balance, greyscale / NIR-like, blur, motion blur, noise,
  JPEG, a 320x240 frame): the image changes, the label does not;
* mount (height, pitch, roll, lens): image and label move together by the ground-plane homography;
  the label's rows are moved as lines and redrawn at CRDLD's width;
* rendered sets (maize, lettuce, late-growth beet, wide canopies, many narrow rows of tiny
  seedlings, dense weeds, other cameras): exact labels from the renderer;
* the same rendered sets on real soil (``soil:maize``, ... ``soil:other-cameras``): every frame re-toned
  (``lab.surface.retone``) with the soil and plant colours of one of the val images (the same one on every run),
  its geometry, leaves, light and labels kept: other crops as a real field shows them, not as the renderer does;
* held-out crops (``crop:onion``, ``crop:brassica``): rendered crops that no training profile renders
  (thin upright onion leaves in narrow rows, broad blue-green brassica plants far apart along the row), so
  they measure what the renders taught beyond the crops they showed.

Each image runs through ``edge.pipeline.Pipeline`` (the runtime's tiling mode) and through the
ExG + Otsu + Hough baseline (``lab.baseline``) exactly as ``edge-eval`` runs them; metrics are
``lab.metrics``' at 512x512. Writes ``suite.json`` (every aggregate), ``report.md`` (one table:
CRDA, row P/R, centre hit and centre angle, model vs baseline, per condition) and ``suite.png``.
Rendered frames go to ``--render-dir`` (default: a temporary folder; never into the repository).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import tempfile
import time
from pathlib import Path
from typing import NoReturn

import cv2
import numpy as np
from tqdm import tqdm

from edge.config import ConfigError
from edge.inference import ModelError
from edge.process import run_command
from export.conditions import CONDITIONS, Condition, draw_label
from lab import metrics
from lab.evaluate import Evaluator, config_from_args, list_labelled
from lab.labels import binary_label
from lab.plotting import pyplot_or_none

log = logging.getLogger("lab.suite")
SIZE = 512
RENDERED = ("maize", "lettuce", "beet-late", "wide-canopy", "narrow-rows", "dense-weeds", "other-cameras")
HELD_OUT = ("onion", "brassica")  # rendered crops no training profile renders: conditions crop:onion, crop:brassica
RENDER_SEED = 20261215
#: table columns: (aggregate key, header, format)
KEYS = [("crda", "CRDA", "{:.3f}"), ("row_precision", "row P", "{:.3f}"), ("row_recall", "row R", "{:.3f}"),
        ("centre_hit_rate", "centre hit", "{:.3f}"), ("centre_angle_err_deg", "centre angle (deg)", "{:.2f}")]


def load_item(img_path: Path, lab_path: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """(512x512 BGR, 512x512 {0, 1} label) or None when either is unreadable."""
    bgr = cv2.imread(str(img_path), cv2.IMREAD_COLOR)
    lab = cv2.imread(str(lab_path), cv2.IMREAD_GRAYSCALE)
    if bgr is None or lab is None:
        return None
    if bgr.shape[:2] != (SIZE, SIZE):
        bgr = cv2.resize(bgr, (SIZE, SIZE), interpolation=cv2.INTER_AREA)
    return bgr, binary_label(lab, (SIZE, SIZE))


def apply_condition(cond: Condition, bgr: np.ndarray, lab: np.ndarray, index: int) -> tuple[np.ndarray, np.ndarray]:
    """The image under ``cond`` and its label ({0, 1}); appearance conditions keep the label as it is."""
    if cond.mount is None:
        out, _ = cond.apply(bgr, [], index)
        return out, lab
    rows = [r.points for r in metrics.gt_rows_from_label(lab)]
    out, moved = cond.apply(bgr, rows, index)
    return out, (draw_label(moved, (SIZE, SIZE)) > 127).astype(np.uint8)


def score(ev: Evaluator, items: list[tuple[np.ndarray, np.ndarray, str]]) -> tuple[dict[str, dict], dict]:
    """({method: aggregate}, the labels' own limit) over (image, label, name) items. The limit: mean
    ``lab.metrics.label_limit_crda`` over the items where it is defined (3+ straight label rows), and
    how many those are; from the same label rows the methods are scored against."""
    per: dict[str, list] = {m: [] for m in ev.methods()}
    limits = []
    for bgr, lab, name in items:
        gt_rows = metrics.gt_rows_from_label(lab)
        limits.append(metrics.label_limit_crda(gt_rows, *lab.shape[:2]))
        for meth, (prob, rows, thr) in ev.predict(bgr).items():
            per[meth].append(metrics.image_metrics(prob, lab, threshold=thr, pred_rows=rows, gt_rows=gt_rows, name=name))
    vals = [v for v in limits if v is not None]
    limit = {"crda": float(np.mean(vals)) if vals else None, "n_images": len(vals)}
    return {m: metrics.aggregate(v) for m, v in per.items()}, limit


def rendered_set(profile: str, count: int, root: Path) -> Path:
    """The rendered set ``profile`` (``count`` frames, seed ``RENDER_SEED``) under ``root``, rendered once."""
    from lab.render_set import render_set

    out = root / f"{profile}-{RENDER_SEED}-{count}"
    if not (out / "DONE").is_file():
        for sub in ("image", "label"):
            if (out / sub).is_dir():
                for p in (out / sub).iterdir():
                    p.unlink()
        if (out / "params.jsonl").is_file():
            (out / "params.jsonl").unlink()
        render_set(out, profile, count, RENDER_SEED, progress=False)
        (out / "DONE").write_text("")
    return out


def soil_references(real: list[np.ndarray]) -> list[int]:
    """Indices of the ``real`` images that can lend their soil (``lab.surface.references``), else all of them."""
    from lab.surface import references

    return references(real) or list(range(len(real)))


def on_real_soil(items: list[tuple[np.ndarray, np.ndarray, str]], real: list[np.ndarray], profile: str,
                 refs: list[int] | None = None) -> list[tuple[np.ndarray, np.ndarray, str]]:
    """``items`` (rendered image, label, name) re-toned by ``lab.surface.retone`` from the ``real`` images (the
    indices ``refs``; default those ``lab.surface.references`` keeps, else all): frame k takes a reference fixed by
    k and ``profile``, mirrored for odd k, so every run and every model sees the same frames."""
    from zlib import crc32

    from lab.surface import retone

    if refs is None:
        refs = soil_references(real)
    off = crc32(profile.encode())
    out = []
    for k, (bgr, lab, name) in enumerate(items):
        ref = real[refs[(off + 7 * k) % len(refs)]]
        out.append((retone(bgr, ref[:, ::-1] if k % 2 else ref), lab, name))
    return out


def run_suite(data_dir: Path, out_dir: Path, cfg, limit: int | None = None, rendered: int = 20,
              conditions: list[str] | None = None, render_dir: Path | None = None, progress: bool = True) -> dict:
    """Score every condition; write suite.json, report.md, suite.png into ``out_dir``; return the summary."""
    soil_names = [f"soil:{p}" for p in RENDERED]
    rendered_names = [f"render:{p}" for p in RENDERED] + soil_names + [f"crop:{p}" for p in HELD_OUT]
    names = conditions or ["clean", *CONDITIONS, *rendered_names]
    unknown = [n for n in names if n != "clean" and n not in CONDITIONS and n not in rendered_names]
    if unknown:
        raise ValueError(f"unknown condition(s) {', '.join(unknown)}; choose from clean, "
                         f"{', '.join(CONDITIONS)}, {', '.join(rendered_names)}")
    pairs = [(i, lab) for i, lab in list_labelled(data_dir) if lab is not None][:limit]
    base: list[tuple[np.ndarray, np.ndarray, str]] = []
    for ip, lp in pairs:
        it = load_item(ip, lp)
        if it is None:
            print(f"edge-suite: {ip}: unreadable image or label, skipped", file=sys.stderr)
            continue
        base.append((it[0], it[1], ip.name))
    if not base and any(n not in rendered_names or n in soil_names for n in names):
        raise FileNotFoundError(f"{data_dir}: no readable labelled images")
    ev = Evaluator(cfg, [cfg.tiling.mode], True, SIZE, 16 / 9)
    methods = ev.methods()
    tmp = None
    if render_dir is None:
        tmp = tempfile.TemporaryDirectory(prefix="edge-suite-")
        render_dir = Path(tmp.name)
    results: list[dict] = []
    soil_real: list[np.ndarray] = []
    soil_refs: list[int] | None = None
    try:
        for name in tqdm(names, desc="edge-suite", disable=not progress, file=sys.stderr):
            t0 = time.time()
            if name in rendered_names:
                prof = name.split(":", 1)[1]
                folder = rendered_set(prof, rendered, Path(render_dir))
                items = []
                for ip, lp in list_labelled(folder):
                    it = load_item(ip, lp) if lp is not None else None
                    if it is not None:
                        items.append((it[0], it[1], ip.name))
                group = {"render": "rendered", "soil": "rendered, real soil"}.get(name.split(":")[0], "held-out crop")
                desc = f"edge-render-set --profile {prof} --count {rendered} --seed {RENDER_SEED}"
                if name in soil_names:
                    if soil_refs is None:  # which val images can lend their soil: found once for all soil:* sets
                        soil_real = [b for b, _, _ in base]
                        soil_refs = soil_references(soil_real)
                    items = on_real_soil(items, soil_real, prof, soil_refs)
                    desc += f", each frame on the soil and plant colours of one of {len(base)} val images"
            elif name == "clean":
                items, group, desc = base, "reference", "the val images as they are"
            else:
                cond = CONDITIONS[name]
                items = [(*apply_condition(cond, b, lab, k), n) for k, (b, lab, n) in enumerate(base)]
                group, desc = cond.group, cond.describe()
            agg, limit = score(ev, items)
            results.append({"condition": name, "group": group, "description": desc, "n_images": len(items),
                            "seconds": round(time.time() - t0, 1), "methods": agg, "label_limit": limit})
            if not progress:
                crda = " ".join(f"{m} {_fmt(a.get('crda'), '{:.3f}')}" for m, a in agg.items())
                print(f"edge-suite: {name}: {len(items)} images, CRDA {crda} ({time.time() - t0:.0f} s)",
                      file=sys.stderr, flush=True)
    finally:
        if tmp is not None:
            tmp.cleanup()
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = {"data": str(data_dir), "limit": limit, "val_images": len(base), "rendered_per_set": rendered,
               "render_seed": RENDER_SEED, "size": SIZE, "methods": methods,
               "model": {"name": ev.model_info.name, "path": str(ev.model_info.path), "sha256": ev.model_info.sha256,
                         "threshold": ev.threshold},
               "tiling": cfg.tiling.mode, "conditions": results}
    (out_dir / "suite.json").write_text(json.dumps(summary, indent=2, default=float) + "\n")
    plotted = plot(results, methods, out_dir / "suite.png")
    (out_dir / "report.md").write_text(report_md(summary, plotted))
    print(table_md(results, methods))
    print(f"wrote {out_dir}/report.md, suite.json" + (", suite.png" if plotted else ""), file=sys.stderr)
    return summary


def _fmt(v, fmt: str) -> str:
    return "n/a" if v is None or (isinstance(v, float) and not np.isfinite(v)) else fmt.format(v)


def table_md(results: list[dict], methods: list[str]) -> str:
    """One markdown table: per condition, model / baseline for each key (model first)."""
    m, b = methods[0], methods[-1]
    head = ("| condition | group | n | " + " | ".join(f"{h} model / base" for _, h, _ in KEYS)
            + " | model >= base (CRDA) | labels' limit (CRDA) |")
    lines = [head, "|" + "---|" * (len(KEYS) + 5)]
    for r in results:
        am, ab = r["methods"][m], r["methods"][b]
        cells = [f"{_fmt(am.get(k), f)} / {_fmt(ab.get(k), f)}" for k, _, f in KEYS]
        cm, cb = am.get("crda"), ab.get("crda")
        ok = "n/a" if cm is None or cb is None else ("yes" if cm >= cb else "**no**")
        lim = r.get("label_limit") or {}
        limit = f"{_fmt(lim.get('crda'), '{:.3f}')} ({lim.get('n_images', 0)})" if lim.get("crda") is not None else "n/a"
        lines.append(f"| {r['condition']} | {r['group']} | {r['n_images']} | " + " | ".join(cells) + f" | {ok} | {limit} |")
    return "\n".join(lines) + "\n"


def report_md(summary: dict, plotted: bool) -> str:
    res, methods = summary["conditions"], summary["methods"]
    md = ["# edge-suite: robustness under field conditions", "",
          f"Model `{summary['model']['name']}` (sha256 {summary['model']['sha256']}, threshold "
          f"{summary['model']['threshold']:.2f}, tiling `{summary['tiling']}`) vs the classical baseline `{methods[-1]}`; "
          f"{summary['val_images']} val images from `{summary['data']}` per condition (limit {summary['limit']}), "
          f"{summary['rendered_per_set']} frames per rendered set (seed {summary['render_seed']}); metrics at "
          f"{summary['size']}x{summary['size']} (`lab.metrics`). Each cell: model / baseline. Centre angle is the mean "
          "over centre-row hits only. The labels' limit: CRDA of each image's straight label rows redrawn "
          "through their common vanishing point, scored against the labels (`lab.metrics.label_limit_crda`; in "
          "brackets, the images with 3+ straight label rows): what the annotators' line errors cost a detector "
          "whose rows meet exactly, as parallel rows on flat ground do.", "", table_md(res, methods), "",
          "## Conditions", ""]
    md += [f"- `{r['condition']}` ({r['group']}): {r['description']}" for r in res]
    md.append("")
    m, b = methods[0], methods[-1]
    worse = [r["condition"] for r in res if (r["methods"][m].get("crda") or 0) < (r["methods"][b].get("crda") or 0)]
    below = [r["condition"] for r in res if (r["methods"][m].get("crda") or 0) < 0.65]
    md += [f"Model CRDA below the baseline's: {', '.join(worse) or 'none'}.",
           f"Model CRDA below 0.65: {', '.join(below) or 'none'}.", ""]
    if plotted:
        md += ["![CRDA per condition](suite.png)", ""]
    return "\n".join(md)


def plot(results: list[dict], methods: list[str], path: Path) -> bool:
    plt = pyplot_or_none(path)
    if plt is None:
        return False
    names = [r["condition"] for r in results]
    y = np.arange(len(names))
    fig, axes = plt.subplots(1, 2, figsize=(11, 0.28 * len(names) + 1.5), sharey=True)
    for ax, key, title in ((axes[0], "crda", "CRDA"), (axes[1], "row_precision", "row precision")):
        for k, meth in enumerate(methods):
            v = [r["methods"][meth].get(key) or 0.0 for r in results]
            ax.barh(y + (0.2 if k == 0 else -0.2), v, height=0.4, label=meth)
        ax.set_title(title)
        ax.set_xlim(0, 1)
        ax.grid(axis="x", alpha=0.3)
    axes[0].axvline(0.65, color="k", lw=0.8, ls="--")
    axes[0].set_yticks(y, names, fontsize=8)
    axes[0].invert_yaxis()
    axes[0].legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="edge-suite", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("data_dir", type=Path, nargs="?", default=Path("../shared/crdld/val"), help="folder with image/ and label/")
    ap.add_argument("--out", type=Path, default=Path("runs/suite"))
    ap.add_argument("--model", type=Path, help="ONNX model (default: the shipped INT8 model)")
    ap.add_argument("--config", type=Path)
    ap.add_argument("--limit", type=int, help="use the first N val images per condition")
    ap.add_argument("--rendered", type=int, default=20, help="frames per rendered set (0: no rendered sets)")
    ap.add_argument("--conditions", help="comma-separated subset (e.g. clean,greyscale,render:maize)")
    ap.add_argument("--render-dir", type=Path, help="keep the rendered sets here (reused on the next run)")
    ap.add_argument("--threads", type=int)
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
    if (a.limit is not None and a.limit <= 0) or a.rendered < 0:
        print("edge-suite: --limit must be positive and --rendered >= 0", file=sys.stderr)
        return 2
    conds = [c.strip() for c in a.conditions.split(",") if c.strip()] if a.conditions else None
    if conds is None and a.rendered == 0:
        conds = ["clean", *CONDITIONS]
    try:
        cfg = config_from_args(a)
        run_suite(a.data_dir, a.out, cfg, limit=a.limit, rendered=a.rendered, conditions=conds,
                  render_dir=a.render_dir, progress=not a.no_progress)
    except (ConfigError, ModelError, FileNotFoundError, ValueError) as e:
        print(f"edge-suite: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"edge-suite: {e.filename or a.out}: {e.strerror or e}", file=sys.stderr)
        return 2
    return 0


def cli() -> NoReturn:
    """``edge-suite``: :func:`main`, leaving through :func:`edge.process.run_command` (a thread still
    inside OpenCV at exit cannot abort the process; Ctrl-C is one line and status 130)."""
    run_command(main, "edge-suite")


if __name__ == "__main__":
    cli()
