"""edge-train: train the row-mask U-Net on CRDLD on a CPU, with checkpoints and resume.

    edge-train --data ../shared/crdld --out runs/edge16 --epochs 40 --seed 0

With ``--teacher T.pt --distill W`` every step also pulls the net's output on the augmented view
towards the teacher's output on the same view before the light-and-camera augmentation (the same
crop, mount and plants, the original colours): ``(1 - W) label loss + W teacher loss``. The net then
learns to see under dusk, greyscale, hard sun or another camera what the teacher sees in the clean
frame, and keeps the teacher's behaviour on clean frames (consistency distillation). The teacher loss
is plain BCE against the teacher's probabilities (its minimum is the teacher's output itself). With
``--extra-teacher E.pt`` as well, the views from the ``--extra`` folders (renders, pseudo-labels) take
their teacher target from E instead (two specialists taught into one net, each on its own images).
With ``--unlabelled DIR`` (images without labels, e.g. CRDLD's unlabelled frames) those views are taught
by the teacher alone (noisy-student self-training on every frame, not only the ones a fan check keeps):
the label loss is taken over the labelled views of a batch, the teacher loss over all of them.

Writes to ``--out``: ``last.pt`` (every epoch; resumed automatically), ``best.pt`` (best val
IoU at the best threshold), ``log.jsonl`` (one line per epoch: train/val loss, val IoU,
accuracy, threshold), ``args.json``. Interrupt it at any time; the same command resumes.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from edge.inference import preprocess
from export.conditions import greyscale
from export.data import (
    AugmentSpec,
    augment_appearance,
    augment_geometry,
    eval_view,
    label_rows,
    load_images,
    load_split,
)
from export.model import (
    CHECKPOINT_ERRORS,
    SPECS,
    CheckpointError,
    UNet,
    UNetSpec,
    count_parameters,
    init_state,
    load_net,
    load_reason,
    read_checkpoint,
)

LOSSES = ("bce", "focal", "bce_dice", "centre")
CENTRE_SIGMA_PX = 1.5  # ``centre`` loss: width of the soft target around the label's centre lines, px at the output size


def centre_target(target: torch.Tensor, sigma: float = CENTRE_SIGMA_PX) -> torch.Tensor:
    """Soft target exp(-d^2 / 2 sigma^2), d = distance (px) to the skeleton of each binary label (N, 1, S, S)."""
    from skimage.morphology import skeletonize

    out = np.zeros(target.shape, np.float32)
    for i, lab in enumerate(target.numpy()[:, 0] > 0.5):
        if not lab.any():
            continue
        far = (~skeletonize(lab)).astype(np.uint8)
        d = cv2.distanceTransform(far, cv2.DIST_L2, 5)
        out[i, 0] = np.exp(-(d * d) / (2 * sigma * sigma))
    return torch.from_numpy(out)


def loss_fn(logits: torch.Tensor, target: torch.Tensor, kind: str, pos_weight: float) -> torch.Tensor:
    """bce: plain BCE (the paper); focal: focal loss gamma 2 (the paper's option);
    bce_dice: BCE with positive-class weight + soft Dice (the default: thin lines are ~5 % of pixels);
    centre: bce_dice against a soft target peaked on the label's centre lines (``centre_target``)."""
    if kind == "centre":
        return loss_fn(logits, centre_target(target), "bce_dice", pos_weight)
    if kind == "bce":
        return F.binary_cross_entropy_with_logits(logits, target)
    if kind == "focal":
        bce = F.binary_cross_entropy_with_logits(logits, target, reduction="none")
        p = torch.sigmoid(logits)
        pt = p * target + (1 - p) * (1 - target)
        alpha = 0.75 * target + 0.25 * (1 - target)
        return (alpha * (1 - pt) ** 2 * bce).mean() * 4.0
    if kind == "bce_dice":
        pw = torch.tensor(pos_weight, dtype=logits.dtype)
        bce = F.binary_cross_entropy_with_logits(logits, target, pos_weight=pw)
        p = torch.sigmoid(logits)
        inter = (p * target).sum(dim=(1, 2, 3))
        dice = 1 - (2 * inter + 1) / (p.sum(dim=(1, 2, 3)) + target.sum(dim=(1, 2, 3)) + 1)
        return bce + dice.mean()
    raise ValueError(f"unknown loss {kind!r}; choose from {LOSSES}")


def batch_loss(logits: torch.Tensor, y: torch.Tensor, labelled: np.ndarray, target: torch.Tensor | None,
               kind: str, pos_weight: float, distill: float) -> torch.Tensor:
    """One step's loss: ``loss_fn`` over the views whose ``labelled`` is True (the label of the others is
    ignored), and with a teacher ``target`` (probabilities, the shape of ``logits``) ``(1 - distill)`` of
    that plus ``distill`` x plain BCE against the target over every view (its minimum is the teacher's
    probability itself, so calibration and threshold carry over). A batch with no labelled view has no
    label term."""
    if labelled.all():
        loss = loss_fn(logits, y, kind, pos_weight)
    elif labelled.any():
        keep = torch.from_numpy(labelled)
        loss = loss_fn(logits[keep], y[keep], kind, pos_weight)
    else:
        loss = logits.new_zeros(())
    if target is None:
        return loss
    return (1 - distill) * loss + distill * F.binary_cross_entropy_with_logits(logits, target)


def lr_at(step: int, total: int, base: float, warmup: int) -> float:
    if step < warmup:
        return base * (step + 1) / warmup
    t = (step - warmup) / max(1, total - warmup)
    return base * (0.02 + 0.98 * 0.5 * (1 + math.cos(math.pi * min(1.0, t))))


def _to_tensor(imgs: list[np.ndarray], size: int) -> torch.Tensor:
    """Model input in channels-last memory order (about 15 % faster convolutions on CPU)."""
    return torch.from_numpy(preprocess(imgs, size)).contiguous(memory_format=torch.channels_last)


@torch.no_grad()
def evaluate(net: UNet, imgs: np.ndarray, labs: np.ndarray, size: int, loss: str, pos_weight: float,
             batch: int = 16) -> dict:
    """Val loss, hard pixel accuracy and IoU at several thresholds (whole image resized to the input, the
    label to the output)."""
    net.eval()
    thresholds = np.array([0.3, 0.4, 0.5, 0.6, 0.7])
    inter = np.zeros(len(thresholds))
    union = np.zeros(len(thresholds))
    correct = np.zeros(len(thresholds))
    total_px = 0
    losses = []
    for i in range(0, len(imgs), batch):
        views = [eval_view(im, lb, size, net.spec.output_size)
                 for im, lb in zip(imgs[i:i + batch], labs[i:i + batch], strict=True)]
        x = _to_tensor([v[0] for v in views], size)
        y = torch.from_numpy(np.stack([v[1] for v in views])[:, None].astype(np.float32))
        logits = net(x)
        losses.append(float(loss_fn(logits, y, loss, pos_weight)) * len(views))
        p = torch.sigmoid(logits).numpy()[:, 0]
        g = y.numpy()[:, 0] > 0.5
        for k, t in enumerate(thresholds):
            m = p >= t
            inter[k] += (m & g).sum()
            union[k] += (m | g).sum()
            correct[k] += (m == g).sum()
        total_px += g.size
    iou = inter / np.maximum(union, 1)
    k = int(np.argmax(iou))
    return {
        "val_loss": sum(losses) / len(imgs),
        "val_iou@0.5": float(iou[2]),
        "val_iou": float(iou[k]),
        "val_threshold": float(thresholds[k]),
        "val_accuracy": float(correct[k] / total_px),
    }


def add_field_augment_args(ap: argparse.ArgumentParser, views: str) -> None:
    """``--mount``, ``--hard-sun`` and ``--camera``: the probabilities of the field augmentation's other
    mounts, hard sun and other cameras (``AugmentSpec``), for edge-train's training views and edge-soup's
    BN views (``views`` names them in the help)."""
    ap.add_argument("--mount", type=float, default=AugmentSpec.mount,
                    help=f"probability of a {views} from another camera mount (height 0.4-1.5 m, pitch 15-50 deg, "
                         "roll +-5 deg, HFOV 50-95 deg)")
    ap.add_argument("--hard-sun", type=float, default=AugmentSpec.hard_sun,
                    help=f"probability of a {views} in hard sun (sharp cast shadows, over-exposure, glare)")
    ap.add_argument("--camera", type=float, default=AugmentSpec.camera,
                    help=f"probability of a {views} at dusk, another white balance, NIR-like, blurred, motion-blurred, "
                         "noisy or from a 320x240 frame")


FIELD_PROBABILITIES = ("grey", "mount", "hard_sun", "camera")
OPTIONAL_PROBABILITIES = ("extra_grey",)  # edge-train only; None when not given


def probability_error(args: argparse.Namespace) -> str | None:
    """One line naming the first of ``--grey``, ``--mount``, ``--hard-sun``, ``--camera`` (and ``--extra-grey``
    where given) outside [0, 1] (NaN included), for edge-train and edge-soup to print before they load anything;
    None when all are in range."""
    for flag in (*FIELD_PROBABILITIES, *OPTIONAL_PROBABILITIES):
        v = getattr(args, flag, None)
        if v is not None and not 0.0 <= v <= 1.0:
            return f"--{flag.replace('_', '-')} {v}: must be a probability in [0, 1]"
    return None


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="edge-train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=Path("../shared/crdld"), help="CRDLD root with train/ and val/")
    ap.add_argument("--extra", type=Path, action="append", default=[],
                    help="extra training folder(s) with image/ and label/ (e.g. rendered fields)")
    ap.add_argument("--extra-share", type=float, default=None,
                    help="share of each epoch's views drawn from the --extra folders (cycling through them over the epochs; "
                         "every CRDLD train image stays in every epoch); default: the extras are simply added to the train set")
    ap.add_argument("--crop-aspect", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                    help="crop w/h range, in source px, of every training view (default: "
                         f"{AugmentSpec.crop_aspect[0]}-{AugmentSpec.crop_aspect[1]}, log-uniform); 0.5625 is one 512 px "
                         "tile of a 16:9 frame squashed to a square, as the runtime's tiles see it")
    ap.add_argument("--extra-aspect", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                    help="crop w/h range of the views drawn from the --extra folders only (default: the CRDLD "
                         "views' range, --crop-aspect)")
    add_field_augment_args(ap, "view")
    ap.add_argument("--area-views", action="store_true",
                    help="area-average the crop of a training view where it shrinks its source, as the runtime "
                         "scales frames (default: bilinear, as every shipped model was trained; the --mount "
                         "homography stays bilinear either way)")
    ap.add_argument("--note", default=None, help="free text stored in args.json (what this run is for)")
    ap.add_argument("--out", type=Path, required=True, help="run folder (checkpoints, logs)")
    ap.add_argument("--spec", choices=sorted(SPECS), default="edge", help="U-Net configuration")
    ap.add_argument("--epochs", type=int, default=40)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--lr", type=float, default=2e-3)
    ap.add_argument("--loss", choices=LOSSES, default="bce_dice")
    ap.add_argument("--pos-weight", type=float, default=3.0, help="positive-class weight of bce_dice")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--limit", type=int, default=None, help="use only the first N images of each split (smoke runs)")
    ap.add_argument("--val-limit", type=int, default=None, help="use only the first N val images (quick ablations)")
    ap.add_argument("--steps-per-epoch", type=int, default=None, help="cap optimiser steps per epoch (smoke runs)")
    ap.add_argument("--init", type=Path, default=None,
                    help="start from this checkpoint's weights (fine-tuning; fresh optimiser and schedule; a narrower net of the same depth "
                         "is widened and missing context layers start as the identity, computing the same function at the start; ignored when --out holds last.pt, which resumes)")
    ap.add_argument("--grey", type=float, default=AugmentSpec.grey,
                    help="probability of a greyscale training view (robustness to other cameras)")
    ap.add_argument("--extra-grey", type=float, default=None,
                    help="probability of a greyscale view for the --extra folders' views only (default: --grey), "
                         "e.g. --grey 1.0 --extra-grey 0.4: CRDLD seen in luma only, the renders in colour")
    ap.add_argument("--val-transform", choices=["none", "grey"], default="none",
                    help="view val through this first (grey: luma only, as a mono camera), so that best.pt is the best "
                         "epoch for that camera (a model for mono cameras)")
    ap.add_argument("--teacher", type=Path, default=None,
                    help="checkpoint whose output on each view before the light-and-camera augmentation is a second "
                         "target (consistency distillation; see --distill)")
    ap.add_argument("--distill", type=float, default=0.5,
                    help="with --teacher: weight W of the teacher target, loss = (1 - W) label loss + W teacher loss")
    ap.add_argument("--extra-teacher", type=Path, default=None,
                    help="with --teacher: the teacher of the views from the --extra folders (default: --teacher for every view)")
    ap.add_argument("--unlabelled", type=Path, action="append", default=[],
                    help="with --teacher: folder(s) of images without labels (image/ inside, or the images themselves) "
                         "whose views are taught by the teacher alone")
    ap.add_argument("--unlabelled-share", type=float, default=None,
                    help="share of each epoch's views drawn from the --unlabelled folders (cycling through them over the "
                         "epochs); default: all of them in every epoch")
    ap.add_argument("--no-progress", action="store_true")
    return ap.parse_args(argv)


@torch.no_grad()
def _teacher_targets(teacher: UNet, extra_teacher: UNet, scenes: list[np.ndarray], is_extra: np.ndarray) -> torch.Tensor:
    """Teacher probabilities (N, 1, out, out) for ``scenes`` (the views before the light-and-camera
    augmentation): ``extra_teacher``'s where ``is_extra``, ``teacher``'s elsewhere; each teacher sees its
    scenes at its own input size (area-resized, as the runtime would)."""
    if extra_teacher is teacher:  # one teacher: one batch (the single-teacher runs' exact targets)
        return torch.sigmoid(teacher(_to_tensor(scenes, teacher.spec.input_size)))
    out = None
    for t, pick in ((teacher, ~is_extra), (extra_teacher, is_extra)):
        where = np.flatnonzero(pick)
        if len(where):
            probs = torch.sigmoid(t(_to_tensor([scenes[i] for i in where], t.spec.input_size)))
            if out is None:
                out = probs.new_empty((len(scenes), *probs.shape[1:]))
            out[torch.from_numpy(where)] = probs
    return out


def _load_teacher(flag: str, path: Path, output_size: int) -> UNet:
    """A frozen teacher net from ``path`` (the ``flag`` it came with); ValueError, naming both, when it is not
    a checkpoint or its output side is not the student's ``output_size`` px."""
    try:
        t = load_net(path)[0].to(memory_format=torch.channels_last)
    except CheckpointError as e:
        raise ValueError(f"{flag} {e}") from None
    if t.spec.output_size != output_size:
        raise ValueError(f"{flag} {path}: output size {t.spec.output_size} px, the net's is {output_size}")
    for p in t.parameters():
        p.requires_grad_(False)
    return t


def _per_epoch(n: int, share: float | None, others: int) -> int:
    """How many of a pool's ``n`` images each epoch takes: all of them without a ``share``, else enough to be
    ``share`` of the epoch's views beside ``others`` views (at most ``n``)."""
    return n if share is None else min(n, round(share / (1 - share) * others))


def _cycle(order: np.ndarray, epoch: int, k: int, offset: int) -> np.ndarray:
    """The ``k`` indices a pool gives ``epoch``: the next slice of its permutation ``order``, cycling over the
    epochs, shifted by the pool's ``offset`` in the training arrays."""
    return order[(epoch * k + np.arange(k)) % max(len(order), 1)] + offset


def _layers_added(n: int, kind: str = "context") -> str:
    return "" if n == 0 else f", {n} {kind} layer{'s' if n > 1 else ''} added"


def _finite_range(r: list[float]) -> bool:
    """0 < lo <= hi < inf (NaN fails)."""
    lo, hi = r
    return 0 < lo <= hi < math.inf


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    # argument errors: refused before any image is loaded
    if (err := probability_error(args)) is not None:
        print(f"edge-train: {err}", file=sys.stderr)
        return 2
    if args.crop_aspect is not None and not _finite_range(args.crop_aspect):
        print("edge-train: --crop-aspect LO HI needs 0 < LO <= HI", file=sys.stderr)
        return 2
    if args.extra_grey is not None and not args.extra:
        print("edge-train: --extra-grey needs --extra folders", file=sys.stderr)
        return 2
    if args.extra_aspect is not None and not (args.extra and _finite_range(args.extra_aspect)):
        print("edge-train: --extra-aspect LO HI needs 0 < LO <= HI and --extra folders", file=sys.stderr)
        return 2
    if args.extra_teacher is not None and (args.teacher is None or not args.extra):
        print("edge-train: --extra-teacher needs --teacher and --extra folders", file=sys.stderr)
        return 2
    if args.unlabelled and args.teacher is None:
        print("edge-train: --unlabelled needs --teacher (its views have no label, only the teacher's target)", file=sys.stderr)
        return 2
    if args.unlabelled_share is not None and not (args.unlabelled and 0 <= args.unlabelled_share < 1):
        print("edge-train: --unlabelled-share must be in [0, 1) and needs --unlabelled folders", file=sys.stderr)
        return 2
    torch.set_num_threads(args.threads)
    spec = SPECS[args.spec]
    size = spec.input_size
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        tr_imgs, tr_labs = load_split(args.data / "train", limit=args.limit)
        va_imgs, va_labs = load_split(args.data / "val", limit=args.val_limit or args.limit)
        if args.val_transform == "grey":
            va_imgs = np.stack([greyscale(im) for im in va_imgs])
        n_main = len(tr_imgs)
        for extra in args.extra:
            ei, el = load_split(extra, limit=args.limit)
            tr_imgs, tr_labs = np.concatenate([tr_imgs, ei]), np.concatenate([tr_labs, el])
        n_labelled = len(tr_imgs)
        for folder in args.unlabelled:  # after every labelled image: indices from n_labelled on
            ui = load_images(folder, limit=args.limit)
            tr_imgs = np.concatenate([tr_imgs, ui])  # no labels: one shared blank stands in (below)
    except (FileNotFoundError, ValueError) as e:
        print(f"edge-train: {e}", file=sys.stderr)
        return 2
    n_extra, n_unl = n_labelled - n_main, len(tr_imgs) - n_labelled
    blank = np.zeros(tr_labs.shape[1:], np.uint8)  # the label of every unlabelled view (batch_loss ignores it)
    if args.unlabelled and n_unl == 0:
        print(f"edge-train: --unlabelled {', '.join(map(str, args.unlabelled))}: no images", file=sys.stderr)
        return 2
    teacher = extra_teacher = None
    if args.teacher is not None:
        if not 0 < args.distill <= 1:
            print("edge-train: --distill must be in (0, 1]", file=sys.stderr)
            return 2
        try:
            teacher = _load_teacher("--teacher", args.teacher, spec.output_size)
            extra_teacher = (teacher if args.extra_teacher in (None, args.teacher)
                             else _load_teacher("--extra-teacher", args.extra_teacher, spec.output_size))
        except ValueError as e:
            print(f"edge-train: {e}", file=sys.stderr)
            return 2
    if args.extra_share is not None and (not 0 <= args.extra_share < 1 or (args.extra_share > 0 and n_extra == 0)):
        print("edge-train: --extra-share must be in [0, 1) and needs --extra folders with images", file=sys.stderr)
        return 2
    per_epoch_extra = _per_epoch(n_extra, args.extra_share, n_main)
    per_epoch_unl = _per_epoch(n_unl, args.unlabelled_share, n_main + per_epoch_extra)
    rows = label_rows(tr_labs) if args.mount > 0 else None  # other mounts move labelled rows only
    extra_order = np.random.default_rng([args.seed, 99]).permutation(n_extra)
    unl_order = np.random.default_rng([args.seed, 98]).permutation(n_unl)
    torch.manual_seed(args.seed)
    net = UNet(spec).to(memory_format=torch.channels_last)
    opt = torch.optim.Adam(net.parameters(), lr=args.lr)
    steps_per_epoch = math.ceil((n_main + per_epoch_extra + per_epoch_unl) / args.batch)
    if args.steps_per_epoch:
        steps_per_epoch = min(steps_per_epoch, args.steps_per_epoch)
    total_steps = steps_per_epoch * args.epochs
    start_epoch, best = 0, -1.0
    last = args.out / "last.pt"
    if last.is_file():
        try:
            ck = read_checkpoint(last)
            if (ck_spec := UNetSpec(**ck["spec"])) != spec:
                print(f"edge-train: {last}: a checkpoint of {ck_spec}, this run asks for {spec} "
                      "(resume with the run's own --spec, or move it away to start the run over)", file=sys.stderr)
                return 2
            net.load_state_dict(ck["model"])
            opt.load_state_dict(ck["optim"])
            start_epoch, best = int(ck["epoch"]) + 1, float(ck["best"])
        except CHECKPOINT_ERRORS as e:
            why = e if isinstance(e, CheckpointError) else f"{last}: not a resumable checkpoint of this run ({load_reason(e)})"
            print(f"edge-train: {why}; move it away to start the run over", file=sys.stderr)
            return 2
        print(f"edge-train: resumed {last} after epoch {start_epoch} (running to {args.epochs})", file=sys.stderr)
        meta_path = args.out / "args.json"
        if meta_path.is_file():
            meta = json.loads(meta_path.read_text())
            meta.setdefault("resumes", []).append({"after_epoch": start_epoch, "epochs": args.epochs})
            meta_path.write_text(json.dumps(meta, indent=2))
    else:
        if args.init is not None:
            try:
                ck = read_checkpoint(args.init)
                init_spec = UNetSpec(**ck["spec"])
                net.load_state_dict(init_state(ck["model"], init_spec, spec, args.seed))
            except CheckpointError as e:
                print(f"edge-train: --init {e}", file=sys.stderr)
                return 2
            except CHECKPOINT_ERRORS as e:
                print(f"edge-train: --init {args.init}: {load_reason(e) if isinstance(e, RuntimeError) else e}", file=sys.stderr)
                return 2
            print(f"edge-train: initialised from {args.init} (epoch {ck.get('epoch', -1) + 1}"
                  + ("" if init_spec.base == spec.base else f", widened from base {init_spec.base} to {spec.base}")
                  + _layers_added(spec.context - init_spec.context)
                  + _layers_added(spec.strips - init_spec.strips, "strip-pooling")
                  + (f", behind a {spec.fold}-plane fold stem" if spec.fold and not init_spec.fold else "") + ")",
                  file=sys.stderr)
        (args.out / "args.json").write_text(json.dumps({**{k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
                                                        "extra": [str(e) for e in args.extra], "extra_images": n_extra,
                                                        "extra_per_epoch": per_epoch_extra,
                                                        "unlabelled": [str(u) for u in args.unlabelled],
                                                        "unlabelled_images": n_unl, "unlabelled_per_epoch": per_epoch_unl,
                                                        "spec_dict": spec.to_dict(), "train_images": n_labelled,
                                                        "val_images": len(va_imgs), "parameters": count_parameters(net)}, indent=2))
    aug = AugmentSpec(out_size=size, label_size=spec.output_size, grey=args.grey, mount=args.mount, hard_sun=args.hard_sun, camera=args.camera,
                      area_views=args.area_views)
    if args.crop_aspect is not None:
        aug = dataclasses.replace(aug, crop_aspect=tuple(args.crop_aspect))
    # the --extra views (indices from n_main on) may crop at their own aspect; the same draws either way
    aug_extra = aug if args.extra_aspect is None else dataclasses.replace(aug, crop_aspect=tuple(args.extra_aspect))
    if args.extra_grey is not None:  # and their own greyscale share
        aug_extra = dataclasses.replace(aug_extra, grey=args.extra_grey)
    for epoch in range(start_epoch, args.epochs):
        rng = np.random.default_rng([args.seed, epoch])
        torch.manual_seed(args.seed * 1000 + epoch)
        if args.extra_share is None:
            pool = np.arange(n_labelled)
        else:  # all of CRDLD train + the next slice of the extras, cycling
            pool = np.concatenate([np.arange(n_main), _cycle(extra_order, epoch, per_epoch_extra, n_main)])
        if n_unl:  # + the next slice of the unlabelled frames, cycling
            pool = np.concatenate([pool, _cycle(unl_order, epoch, per_epoch_unl, n_labelled)])
        order = rng.permutation(pool.astype(np.int64))
        net.train()
        t0, run_loss = time.time(), []
        bar = tqdm(range(steps_per_epoch), desc=f"epoch {epoch + 1}/{args.epochs}", disable=args.no_progress,
                   file=sys.stderr, dynamic_ncols=True)
        for s in bar:
            idx = order[s * args.batch:(s + 1) * args.batch]
            scenes, views = [], []  # per image: scene, then light and camera (the draw order of export.data.augment)
            for i in idx:
                a = aug_extra if n_main <= i < n_labelled else aug
                scenes.append(augment_geometry(tr_imgs[i], tr_labs[i] if i < n_labelled else blank, a, rng,
                                               None if rows is None or i >= n_labelled else rows[i]))
                views.append(augment_appearance(scenes[-1][0], a, rng))
            x = _to_tensor(views, size)
            y = torch.from_numpy(np.stack([lb for _, lb in scenes])[:, None].astype(np.float32))
            for g in opt.param_groups:
                g["lr"] = lr_at(epoch * steps_per_epoch + s, total_steps, args.lr, warmup=steps_per_epoch)
            logits = net(x)
            labelled = idx < n_labelled
            target = None if teacher is None else _teacher_targets(
                teacher, extra_teacher, [im for im, _ in scenes], (idx >= n_main) & labelled)
            loss = batch_loss(logits, y, labelled, target, args.loss, args.pos_weight, args.distill)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            run_loss.append(loss.item())
            bar.set_postfix(loss=f"{np.mean(run_loss[-20:]):.4f}")
        metrics = evaluate(net, va_imgs, va_labs, size, args.loss, args.pos_weight)
        rec = {"epoch": epoch + 1, "train_loss": float(np.mean(run_loss)), **metrics,
               "lr": opt.param_groups[0]["lr"], "seconds": round(time.time() - t0, 1)}
        improved = metrics["val_iou"] > best
        best = max(best, metrics["val_iou"])
        state = {"model": net.state_dict(), "optim": opt.state_dict(), "epoch": epoch, "best": best,
                 "spec": spec.to_dict(), "metrics": rec, "threshold": metrics["val_threshold"],
                 "loss": args.loss, "seed": args.seed}
        torch.save(state, args.out / "last.tmp")
        (args.out / "last.tmp").replace(last)
        if improved:
            torch.save(state, args.out / "best.pt")
        with open(args.out / "log.jsonl", "a") as f:
            f.write(json.dumps(rec) + "\n")
        print(f"epoch {epoch + 1}: " + " ".join(f"{k}={v:.4f}" if isinstance(v, float) else f"{k}={v}" for k, v in rec.items())
              + (" *" if improved else ""), file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
