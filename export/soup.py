"""edge-soup: average two checkpoints of one lineage in weight space (WiSE-FT), then re-estimate BN.

    edge-soup runs/ctx4/best.pt runs/gen1/last.pt --alpha 0.5 --out runs/soup1 \\
        --data ../shared/crdld --extra /work/data/render-dr1 --recalib 512

Robust fine-tuning by weight interpolation (Wortsman et al., "Robust fine-tuning of zero-shot models",
CVPR 2022): when model B was fine-tuned from model A (or both share a parent), the weights
``(1 - alpha) * A + alpha * B`` often keep most of B's gain on the new data while giving back less of A's
accuracy on A's data. Here A is a CRDLD-tuned model and B its fine-tune on domain-randomised renders,
pseudo-labels and harder augmentation, so alpha trades val (CRDLD) against the robustness suite.

Batch-norm running statistics do not interpolate like weights (the mean of two nets' activation
statistics is not the statistics of the mean net), so ``--recalib N`` re-estimates them: N augmented
training views (``export.data.augment``, as edge-train draws them, from ``--data``'s train split and the
``--extra`` folders in proportion) run through the averaged net in train mode without gradients, with a
cumulative average (``torch.optim.swa_utils.update_bn``). Only the BN buffers change. Which views matter:
the statistics follow the views, so ``--extra-share`` (the share drawn from the ``--extra`` folders) and
``--grey``, ``--mount``, ``--hard-sun`` and ``--camera`` (as edge-train's) let them match what the parents
were trained on; ``--recalib 0`` keeps the parents' running statistics, averaged with the weights.

When B's net has layers that A's lacks (B was fine-tuned from A with context or strip-pooling layers added
as the identity, ``edge-train --init A --spec ...``), A is first lifted to B's architecture exactly as that
fine-tune started (``export.model.init_state`` with B's seed): A's weights then are B's starting point, and
the average runs along the fine-tune's own path (the new layers' zero output conv grows with alpha).

Writes ``<out>/best.pt`` (an edge-train checkpoint: ``edge-export`` takes it; its threshold chosen on
val like edge-train's), ``<out>/args.json`` and ``<out>/log.jsonl`` (one line: the val metrics), so
``edge-model-card`` can describe it like a training run.

Exit status: 0 done, 2 a checkpoint or data folder cannot be used (one line on stderr).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

from export.data import AugmentSpec, augment, label_rows, load_split
from export.model import UNet, UNetSpec, count_parameters, init_state, read_checkpoint
from export.train import _to_tensor, add_field_augment_args, evaluate, probability_error


def average_states(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor], alpha: float) -> dict[str, torch.Tensor]:
    """``(1 - alpha) * a + alpha * b`` for float tensors; integer buffers (BN's batch counters) from ``b``.

    Examples
    --------
    >>> import torch
    >>> s = average_states({"w": torch.zeros(2), "n": torch.tensor(3)}, {"w": torch.ones(2), "n": torch.tensor(5)}, 0.25)
    >>> s["w"].tolist(), int(s["n"])
    ([0.25, 0.25], 5)
    """
    if a.keys() != b.keys():
        missing = sorted(set(a) ^ set(b))[:3]
        raise ValueError(f"the checkpoints have different layers ({', '.join(missing)} ...): not one lineage")
    out = {}
    for k, va in a.items():
        vb = b[k]
        if va.shape != vb.shape:
            raise ValueError(f"layer {k}: shapes {tuple(va.shape)} and {tuple(vb.shape)} differ")
        out[k] = torch.lerp(va, vb, alpha) if va.is_floating_point() else vb.clone()
    return out


def recalibrate_bn(net: UNet, imgs: np.ndarray, labs: np.ndarray, n: int, spec: AugmentSpec, seed: int,
                   batch: int = 16, p: np.ndarray | None = None) -> int:
    """Re-estimate every BatchNorm's running mean/var from ``n`` augmented views (torch's
    ``swa_utils.update_bn``: statistics reset, then a cumulative average); returns the views used.
    ``p``: each image's probability of being drawn (default: uniform, without replacement when n fits)."""
    rng = np.random.default_rng([seed, 7])
    rows = label_rows(labs) if spec.mount > 0 else None
    if p is None:
        idx = rng.choice(len(imgs), size=n, replace=n > len(imgs))
    else:
        idx = rng.choice(len(imgs), size=n, replace=True, p=p / p.sum())

    def batches():
        for i in range(0, n, batch):
            views = [augment(imgs[j], labs[j], spec, rng, None if rows is None else rows[j]) for j in idx[i:i + batch]]
            yield _to_tensor([v[0] for v in views], spec.out_size)

    torch.optim.swa_utils.update_bn(batches(), net)
    net.eval()
    return n


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="edge-soup", description=__doc__.split("\n\n")[0])
    ap.add_argument("a", type=Path, help="checkpoint A (alpha = 0)")
    ap.add_argument("b", type=Path, help="checkpoint B (alpha = 1): the same architecture, or A's with layers added")
    ap.add_argument("--alpha", type=float, default=0.5, help="weight of B, 0..1")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--data", type=Path, required=True, help="CRDLD root (train/ for BN, val/ for the threshold)")
    ap.add_argument("--extra", type=Path, action="append", default=[], help="more labelled folders for BN views")
    ap.add_argument("--recalib", type=int, default=512, help="augmented views for BN statistics (0: keep averaged)")
    ap.add_argument("--grey", type=float, default=0.3, help="greyscale share of the BN views (as edge-train --grey)")
    add_field_augment_args(ap, "BN view")
    ap.add_argument("--extra-share", type=float, default=None,
                    help="share of the BN views drawn from the --extra folders (default: in proportion to their images)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--note", default="")
    args = ap.parse_args(argv)
    if not 0.0 <= args.alpha <= 1.0:
        print(f"edge-soup: --alpha {args.alpha}: must be in [0, 1]", file=sys.stderr)
        return 2
    if (err := probability_error(args)) is not None:
        print(f"edge-soup: {err}", file=sys.stderr)
        return 2
    if args.extra_share is not None and (not 0.0 <= args.extra_share < 1.0 or not args.extra):
        print("edge-soup: --extra-share must be in [0, 1) and needs --extra folders", file=sys.stderr)
        return 2
    torch.set_num_threads(args.threads)
    t0 = time.time()
    try:
        cks = {}
        for name, p in (("a", args.a), ("b", args.b)):
            cks[name] = read_checkpoint(p)  # CheckpointError (a ValueError) names the file
        spec = UNetSpec(**cks["b"]["spec"])
        lifted = cks["a"]["spec"] != cks["b"]["spec"]
        if lifted:  # B adds layers to A's net: A as B's fine-tune started (the identity layers, B's seed)
            try:
                cks["a"]["model"] = init_state(cks["a"]["model"], UNetSpec(**cks["a"]["spec"]), spec,
                                               int(cks["b"].get("seed") or 0))
            except ValueError as e:
                raise ValueError(f"{args.a} and {args.b}: different specs {cks['a']['spec']} / "
                                 f"{cks['b']['spec']} ({e})") from e
        state = average_states(cks["a"]["model"], cks["b"]["model"], args.alpha)
        tr_imgs, tr_labs = load_split(args.data / "train")
        n_main = len(tr_imgs)
        for extra in args.extra:
            ei, el = load_split(extra)
            tr_imgs, tr_labs = np.concatenate([tr_imgs, ei]), np.concatenate([tr_labs, el])
        va_imgs, va_labs = load_split(args.data / "val")
    except (FileNotFoundError, ValueError) as e:
        print(f"edge-soup: {e}", file=sys.stderr)
        return 2
    net = UNet(spec).to(memory_format=torch.channels_last)
    net.load_state_dict(state)
    aug = AugmentSpec(out_size=spec.input_size, grey=args.grey, mount=args.mount, hard_sun=args.hard_sun,
                      camera=args.camera)
    weights = None
    if args.extra_share is not None and len(tr_imgs) > n_main:
        weights = np.where(np.arange(len(tr_imgs)) < n_main, (1 - args.extra_share) / n_main,
                           args.extra_share / (len(tr_imgs) - n_main))
    used = recalibrate_bn(net, tr_imgs, tr_labs, args.recalib, aug, args.seed, p=weights) if args.recalib > 0 else 0
    metrics = evaluate(net, va_imgs, va_labs, spec.input_size, cks["b"].get("loss", "bce_dice"), 3.0)
    rec = {"epoch": 1, "train_loss": None, **metrics, "lr": 0.0, "seconds": round(time.time() - t0, 1)}
    args.out.mkdir(parents=True, exist_ok=True)
    torch.save({"model": net.state_dict(), "epoch": 0, "best": metrics["val_iou"], "spec": spec.to_dict(),
                "metrics": rec, "threshold": metrics["val_threshold"], "loss": cks["b"].get("loss"),
                "seed": args.seed, "soup": {"a": str(args.a), "b": str(args.b), "alpha": args.alpha,
                                            "recalib_views": used, "a_lifted": lifted}}, args.out / "best.pt")
    (args.out / "args.json").write_text(json.dumps({
        "soup_of": [str(args.a), str(args.b)], "alpha": args.alpha, "recalib": used, "grey": args.grey,
        "mount": args.mount, "hard_sun": args.hard_sun, "camera": args.camera, "extra_share": args.extra_share,
        "data": str(args.data), "extra": [str(e) for e in args.extra], "seed": args.seed, "init": str(args.b),
        "note": args.note or f"weight average (1 - {args.alpha}) x {args.a} + {args.alpha} x {args.b}, "
                             + (f"BN re-estimated on {used} augmented training views" if used else "BN statistics averaged"),
        "spec_dict": spec.to_dict(), "parameters": count_parameters(net), "epochs": 0, "lr": 0.0,
        "loss": cks["b"].get("loss"), "batch": 16, "train_images": len(tr_imgs), "val_images": len(va_imgs)},
        indent=2))
    (args.out / "log.jsonl").write_text(json.dumps(rec) + "\n")
    print(f"edge-soup: {args.out / 'best.pt'}: alpha {args.alpha}" + (", A lifted to B's layers" if lifted else "")
          + f", BN from {used} views, val IoU "
          f"{metrics['val_iou']:.4f} at {metrics['val_threshold']} ({rec['seconds']} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
