"""Write the model card (``MODEL_CARD.md``) from the export card, the training log and edge-eval.

    python -m export.model_card --models edge/models --run runs/edge16 \
        --eval runs/eval-val/metrics.json [--eval-extra NAME=runs/eval-x/metrics.json ...]

Merges the val metrics into ``model_card.json`` (``val_metrics``) and renders ``MODEL_CARD.md``.
Every figure comes from a file a command wrote; nothing is typed in by hand.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

KEYS = [("accuracy", "pixel accuracy", 3), ("iou", "IoU (hard)", 3), ("angle_error_deg", "paper angle error (deg)", 2),
        ("angle_defined_share", "angle error defined on", 2), ("crda", "CRDA", 3), ("row_precision", "row precision", 3),
        ("row_recall", "row recall", 3), ("centre_hit_rate", "centre-row hit rate", 3),
        ("centre_angle_err_deg", "centre-row angle error (deg)", 2), ("centre_x_err_px", "centre-row x error (px @512)", 1)]


AUGMENTATION = ("Augmentation (`export/data.py: AugmentSpec`): random crops (35-100 % of the area, biased to the lower "
                "image) with aspect changes (w/h 0.45-1.4, so 512x512 tiles of 16:9 frames look like training data), "
                "rotation +-8 deg, horizontal flips, hue (+-16 deg always, +-80 deg for 15 %), saturation, brightness, "
                "contrast, white balance, plant growth/shrink (morphology on excess green), shadows, greyscale "
                "({grey:.0f} % of views), blur, noise, JPEG artefacts; with `--mount`, `--hard-sun`, `--camera`: warps "
                "to other camera heights, pitches, rolls and fields of view, hard cast shadows and glare, other "
                "sensors' colour and resolution.")


def _fmt(v, nd: int) -> str:
    return "n/a" if v is None else f"{v:.{nd}f}"


def table(tables: dict[str, dict]) -> list[str]:
    methods = list(tables)
    out = ["| metric | " + " | ".join(methods) + " |", "|---|" + "---|" * len(methods)]
    for k, name, nd in KEYS:
        out.append(f"| {name} | " + " | ".join(_fmt(tables[m].get(k), nd) for m in methods) + " |")
    out.append("| images | " + " | ".join(str(tables[m].get("n_images")) for m in methods) + " |")
    return out


def _resumes(resumes: list[dict]) -> str:
    """One sentence on a run's resumes (edge-train's args.json "resumes"), or that it ran through."""
    if not resumes:
        return " Ran without a resume."
    steps = ", ".join(f"after epoch {r['after_epoch']} with --epochs {r['epochs']}" for r in resumes)
    return f" Resumed {steps} (the cosine schedule follows the final epoch count from the resume on)."


def _run_note(args: dict) -> str:
    """The card's ' Run note: <note>.' sentence from a run's args.json (``--note`` of edge-train or
    edge-soup), or an empty string."""
    return f" Run note: {args['note']}." if args.get("note") else ""


def _epoch_table(log: list[dict]) -> list[str]:
    """Markdown table of a training log (edge-train's log.jsonl), one row per epoch."""
    return ["| epoch | train loss | val loss | val IoU | threshold | s |", "|---|---|---|---|---|---|",
            *(f"| {r['epoch']} | {r['train_loss']:.4f} | {r['val_loss']:.4f} | {r['val_iou']:.4f} | "
              f"{r['val_threshold']} | {r['seconds']:.0f} |" for r in log)]


def _epoch_of(ckpt: Path, log: list[dict]) -> dict:
    """The log line of the epoch a checkpoint holds: edge-train's best.pt is the best val IoU, its
    last.pt (and a final.pt copied from it) the last epoch."""
    return max(log, key=lambda r: r["val_iou"]) if ckpt.name == "best.pt" else log[-1]


def _val_name(args: dict) -> str:
    """What a run's epochs were scored on: ``val``, or ``greyscale val`` (``edge-train --val-transform grey``)."""
    return "greyscale val" if args.get("val_transform") == "grey" else "val"


def _soup_sentence(args: dict, log: list[dict]) -> str:
    """One paragraph on an edge-soup run (its args.json has ``soup_of``)."""
    a, b = args["soup_of"]
    alpha = float(args["alpha"])
    val = f" (val IoU {log[-1]['val_iou']:.3f} at threshold {log[-1]['val_threshold']})" if log else ""
    if not args.get("recalib"):
        bn = "batch-norm statistics averaged with the weights (not re-estimated)"
    else:
        extra = ", ".join(f"`{e}`" for e in args.get("extra", [])) or "no extra folder"
        if args.get("extra_share") is not None:
            extra += f" ({100 * float(args['extra_share']):.0f} % of the views)"
        views = [f"greyscale {100 * float(args.get('grey', 0.3)):.0f} %"] + [
            f"{name} {100 * float(args[key]):.0f} %" for key, name in
            (("mount", "other mounts"), ("hard_sun", "hard sun"), ("camera", "other cameras")) if args.get(key)]
        bn = (f"batch-norm statistics re-estimated on {args.get('recalib')} augmented training views "
              f"(`{args.get('data')}` train split and {extra}, {', '.join(views)}, seed {args.get('seed')})")
    return (f"Weight average by `edge-soup` (WiSE-FT, no gradient step): {1 - alpha:g} x `{a}` + {alpha:g} x `{b}`, "
            f"{bn}; threshold chosen on val{val}. Both parents are described in this card." + _run_note(args))


def _parent_run(ckpt: Path, depth: int = 0, seen: set[str] | None = None) -> list[str]:
    """Markdown lines describing the run a fine-tuned model was initialised from (its args.json and log),
    and, when that run was itself initialised from another (or averaged from two), those runs too.

    ``seen`` collects the run folders already described in this card: a lineage that reaches one run
    twice (two parents with a common ancestor) describes it once and points back to it after."""
    run = ckpt.parent
    seen = set() if seen is None else seen
    if str(run) in seen:
        return [f"`{ckpt}`: its run `{run}` is described above."]
    seen.add(str(run))
    try:
        args = json.loads((run / "args.json").read_text())
        log = [json.loads(x) for x in (run / "log.jsonl").read_text().splitlines() if x.strip()]
    except (OSError, ValueError):
        return [f"Initialised from `{ckpt}` (its run folder is not available)."]
    if args.get("soup_of"):
        out = [f"### Weight average: `{run}`", "", _soup_sentence(args, log)]
        if depth < 4:
            for parent in args["soup_of"]:
                out += ["", *_parent_run(Path(parent), depth + 1, seen)]
        return out
    ep = _epoch_of(ckpt, log)
    out = [f"### Initialisation: `{run}`", "",
           ("From scratch" if not args.get("init") else f"Fine-tuned from `{args['init']}`")
           + f": U-Net `{args.get('spec', 'edge')}` ({', '.join(f'{k} {v}' for k, v in args.get('spec_dict', {}).items())}), "
           f"loss `{args['loss']}` (positive-class weight {args['pos_weight']}), Adam lr {args['lr']}, "
           f"batch {args['batch']}, seed {args['seed']}, greyscale {100 * float(args.get('grey', 0.08)):.0f} % of views, "
           f"{len(log)} epochs; `{ckpt.name}` is epoch {ep['epoch']} ({_val_name(args)} IoU {ep['val_iou']:.3f})."
           + _extras(args) + _resumes(args.get("resumes", [])) + _run_note(args), "",
           *_epoch_table(log)]
    if args.get("init") and depth < 4:
        out += ["", *_parent_run(Path(args["init"]), depth + 1, seen)]
    return out


def _extras(args: dict) -> str:
    """The extra training data, augmentation, view aspect and distillation of a run (edge-train --extra,
    --mount, --crop-aspect, --teacher, ...), if any."""
    extra = args.get("extra") or []
    aug = {k: args.get(k) for k in ("mount", "hard_sun", "camera") if args.get(k)}
    parts = []
    if extra:
        parts.append(f"{100 * float(args.get('extra_share', 0)):.0f} % of each epoch from "
                     + ", ".join(f"`{e}`" for e in extra))
    if aug:
        parts.append("augmentation shares " + ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in aug.items()))
    for key, what in (("crop_aspect", "every view"), ("extra_aspect", "the extra folders' views")):
        if args.get(key):
            lo, hi = args[key]
            parts.append(f"{what} cropped at width / height {lo:g}-{hi:g}")
    if args.get("teacher"):
        parts.append(f"consistency distillation from `{args['teacher']}` ({100 * float(args.get('distill', 0)):.0f} % "
                     "of the loss: the teacher's output on the same view before the light and camera changes)")
        if args.get("extra_teacher") and args["extra_teacher"] != args["teacher"]:
            parts.append(f"the extra folders' views taught by `{args['extra_teacher']}` instead")
    if args.get("unlabelled"):
        parts.append(f"{args.get('unlabelled_per_epoch')} of {args.get('unlabelled_images')} unlabelled frames from "
                     + ", ".join(f"`{u}`" for u in args["unlabelled"]) + " in each epoch, taught by the teacher alone "
                     "(no label term)")
    return " " + "; ".join(parts) + "." if parts else ""


def _architecture(spec: dict) -> str:
    """The card's sentence for a ``UNetSpec`` dict: levels, channels, context, strip and fold layers, input and
    output sides (px)."""
    n_ctx = int(spec.get("context", 0))
    ctx = (f"; {n_ctx} dilated residual context layers after the bottleneck (dilations "
           f"{', '.join(str(2 ** (i + 1)) for i in range(n_ctx))}: 3x3 conv to half the channels, BN, ReLU, 1x1 conv back, "
           f"added to the input)" if n_ctx else "")
    strips = (", a strip-pooling layer at the bottleneck (every cell gets the means of its column and its image row)"
              if int(spec.get("strips", 0)) else "")
    side, planes = int(spec["input_size"]), int(spec.get("fold", 0))
    fold = (f"; a learned 2x2 stride-2 fold stem to {planes} planes in front, so the U-Net runs at "
            f"{side // 2} px while every input pixel is read" if planes else "")
    out = f"at half the input side ({side // 2}x{side // 2})" if planes else "at the same size"
    return (f"U-Net, {spec['levels']} levels, {spec['base']} base channels (doubling per level), conv-BN-ReLU x2 per "
            f"level{ctx}{strips}{fold}, bilinear upsampling, sigmoid output; input 3x{side}x{side} RGB "
            f"normalised by ImageNet mean/std (`edge.inference.preprocess`), output row probability {out}")


def _read_text(path: Path) -> str:
    """The text of ``path``; ValueError naming the file when it is missing or unreadable."""
    try:
        return path.read_text()
    except FileNotFoundError:
        raise ValueError(f"{path}: not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: cannot be read ({e})") from None


def _read_json(path: Path, keys: tuple[str, ...] = ()) -> dict:
    """A JSON object from ``path`` that has ``keys``; ValueError naming the file otherwise."""
    text = _read_text(path)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not valid JSON ({e})") from None
    missing = [k for k in keys if k not in doc] if isinstance(doc, dict) else list(keys) or ["an object"]
    if missing:
        raise ValueError(f"{path}: no {', '.join(missing)}")
    return doc


def _read_log(path: Path) -> list[dict]:
    """The epoch records of an edge-train / edge-soup ``log.jsonl`` (at least one, each with ``val_iou``)."""
    log = []
    for n, line in enumerate(_read_text(path).splitlines(), 1):
        if line.strip():
            try:
                rec = json.loads(line)
            except json.JSONDecodeError as e:
                raise ValueError(f"{path}: line {n}: not valid JSON ({e})") from None
            if not isinstance(rec, dict) or "val_iou" not in rec:
                raise ValueError(f"{path}: line {n}: not an epoch record (no val_iou)")
            log.append(rec)
    if not log:
        raise ValueError(f"{path}: no epochs")
    return log


def _read_eval(path: Path) -> dict:
    """An edge-eval ``metrics.json``: ValueError naming the file when it is not one."""
    ev = _read_json(path, ("data", "model", "size", "tables", "notes"))
    if not isinstance(ev["tables"], dict) or "all" not in ev["tables"]:
        raise ValueError(f"{path}: no tables.all (not an edge-eval metrics.json)")
    return ev


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", type=Path, default=Path("edge/models"))
    ap.add_argument("--run", type=Path, required=True, help="the edge-train run folder (args.json, log.jsonl)")
    ap.add_argument("--eval", type=Path, required=True, help="edge-eval metrics.json on val")
    ap.add_argument("--eval-extra", action="append", default=[], metavar="NAME=PATH",
                    help="more edge-eval metrics.json files (robustness checks), shown in their own table")
    ap.add_argument("--commands", type=Path, help="a shell script of the exact commands, copied into the card")
    a = ap.parse_args(argv)
    card_path = a.models / "model_card.json"
    try:  # every input is read and checked before anything is written
        card = _read_json(card_path, ("name", "models", "spec", "threshold", "onnx_opset", "torch_onnx_max_abs_diff",
                                      "calibration"))
        args = _read_json(a.run / "args.json")
        log = _read_log(a.run / "log.jsonl")
        ev = _read_eval(a.eval)
        extras = []
        for extra in a.eval_extra:
            name, sep, path = extra.partition("=")
            if not sep or not name or not path:
                raise ValueError(f"--eval-extra {extra!r}: expected NAME=PATH")
            extras.append((name, _read_eval(Path(path))))
        commands = _read_text(a.commands) if a.commands else None
    except ValueError as e:
        print(f"model_card: {e}", file=sys.stderr)
        return 2
    card["val_metrics"] = {"source": str(a.eval), "tables": ev["tables"]["all"]}
    card["training"] = {k: args.get(k) for k in ("data", "spec", "loss", "pos_weight", "lr", "batch", "seed",
                                                 "train_images", "val_images", "parameters", "resumes", "grey", "init")}
    card["training"]["epochs_run"] = 0 if args.get("soup_of") else len(log)
    if args.get("soup_of"):
        card["training"].update(soup_of=args["soup_of"], alpha=args["alpha"], recalib=args.get("recalib"))
    card_path.write_text(json.dumps(card, indent=2) + "\n")

    par = card.get("parity", {})
    best = max(log, key=lambda r: r["val_iou"])
    md = [f"# Model card: {card['name']}", "",
          "Crop-row line segmentation U-Net for the croprow-edge service (de Silva et al., ICRA 2022, made small for a CPU).", "",
          "## Files", "",
          "| file | precision | bytes | sha256 (first 12) |", "|---|---|---|---|"]
    for name, m in card["models"].items():
        md.append(f"| `{name}` | {m['precision']} | {m['bytes']:,} | `{m['sha256']}` |")
    spec = card["spec"]
    md += ["", "The runtime default is the INT8 model (`edge/config.py: ModelConfig.path`).", "",
           "## Model", "",
           f"{_architecture(spec)}; "
           f"{args.get('parameters', 0):,} parameters. Mask threshold {card['threshold']} (chosen on val by `edge-train` or `edge-soup`). "
           f"ONNX opset {card['onnx_opset']}, dynamic batch; max |torch - ONNX| = {card['torch_onnx_max_abs_diff']:.1e}.", "",
           "## Training", ""]
    if args.get("soup_of"):
        md.append(_soup_sentence(args, log))
        seen: set[str] = set()
        for parent in args["soup_of"]:
            md += ["", *_parent_run(Path(parent), seen=seen)]
    else:
        md += [f"Data: CRDLD train split (`{args['data']}/train`, labels resized and thresholded at 127"
               + (f"; {args['train_images']} images with the extra folders" if args.get("extra") else
                  f", {args['train_images']} images") + f"), selected on {_val_name(args)} ({args['val_images']} images) by hard IoU at "
               f"the best of five thresholds. Loss `{args['loss']}` (BCE with positive-class weight {args['pos_weight']} + "
               f"soft Dice), Adam lr {args['lr']} with one warm-up epoch and cosine decay, batch {args['batch']}, seed "
               f"{args['seed']}, {len(log)} epochs run on 2 CPU cores; shipped checkpoint: epoch {best['epoch']} ({_val_name(args)} IoU "
               f"{best['val_iou']:.3f} at threshold {best['val_threshold']})." + _extras(args) + _resumes(args.get("resumes", []))
               + (f" Initialised from `{args['init']}` (fine-tuning; that run is described below)." if args.get("init") else "")
               + _run_note(args), "",
               AUGMENTATION.format(grey=100 * float(args.get("grey", 0.08))), "",
               *_epoch_table(log)]
        if args.get("init"):
            md += ["", *_parent_run(Path(args["init"]))]
    md += ["", "## Validation (edge-eval, onnxruntime, CRDLD val)", "",
           f"`edge-eval {ev['data']}`; model `{Path(ev['model']['path']).name}` (sha256 {ev['model']['sha256']}); metrics at "
           f"{ev['size']}x{ev['size']}; the 16:9 aspect restored before the pipeline. {ev['notes']}", ""]
    if "rows" in ev:
        r = ev["rows"]
        md += [f"Rows were found above {ev['model']['threshold'] * r['threshold_share']:.2f} (`threshold_share` "
               f"{r['threshold_share']} x the model threshold), fit band `fit_tol_frac` {r['fit_tol_frac']}, vanishing "
               f"point {'on' if r['vanishing_point'] else 'off'}; every `[rows]` setting of this evaluation: "
               f"`{json.dumps(r, separators=(',', ':'))}`.", ""]
    md += table(ev["tables"]["all"])
    for name, e in extras:
        md += ["", f"### {name}", "", f"`{e['data']}`, transform `{e.get('transform', 'none')}`", ""]
        md += table(e["tables"]["all"])
    md += ["", "## INT8 quantisation and parity", "",
           f"onnxruntime `quantize_static`, QDQ, per-channel, QUInt8 activations / QInt8 weights, calibrated on "
           f"{card['calibration']['images']} images of `{card['calibration']['folder']}` (whole frames and 16:9-tile-like crops).", "",
           f"* fp32 vs INT8 hard-mask IoU on {par.get('val_images')} val images: pooled {par.get('mask_iou_pooled', 0):.3f}, "
           f"mean {par.get('mask_iou_mean', 0):.3f}, min {par.get('mask_iou_min', 0):.3f}",
           f"* per 512x512 tile ({par.get('timing')}, {par.get('threads')} threads): fp32 "
           f"{par.get('ms_per_tile_fp32', 0):.1f} ms, INT8 {par.get('ms_per_tile_int8', 0):.1f} ms, "
           f"speed-up {par.get('int8_speedup', 0):.2f}x", ""]
    if commands is not None:
        md += ["## Exact commands", "", "```", commands.strip(), "```", ""]
    (a.models / "MODEL_CARD.md").write_text("\n".join(md) + "\n")
    print(f"wrote {a.models / 'MODEL_CARD.md'} and updated {card_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
