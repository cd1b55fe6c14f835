"""edge-detect: row masks and rows for still images.

``edge-detect IMAGES_OR_DIRS... --out DIR [--model PATH] [--mode tiles|squash] [--config FILE]``

For every image (folders: their image files, natural order, not recursive) writes
``DIR/<stem>.png`` -- the row mask, 0/255, at the input's own resolution (stitched straight
at that size) -- and appends one JSON line to ``DIR/rows.jsonl``::

    {"image": "<file name>", "mask": "<stem>.png", "width": W, "height": H,
     "rows": [{"points": [[x, y], ...], "confidence": c, "angle_deg": a, "curved": b}, ...],
     "quality": {"verdict": "ok" | "degraded" | "no_rows", "reason": "..."}}

A frame the image-quality check rejects (``edge.evidence``: blank, black, saturated, no
detail) has no rows; rows also need mask support at the model threshold itself.

Row points are in the input image's pixels (x right, y down, origin top-left), near -> far.
A stem seen twice gets ``-2``, ``-3``... appended to its mask name. Images are decoded by
``edge.source.decode_image`` (the replay source's checks: truncated JPEG/PNG, non-images,
too small), so unreadable files are named on stderr and skipped. An MCAP recording
(``edge-daemon --record``) stands for its camera frames: ``"image"`` is ``<file>.mcap#<frame>``,
the mask ``<stem>_<frame>.png``.

Exit status: 0 all images done, 1 some image failed, 2 usage/config/model error or output
that cannot be written (one line naming the file). A write that fails mid-run (disk full,
file size limit, read-only or vanished folder) stops the run at once -- every later write
would fail the same way -- after removing the partly written mask; ``rows.jsonl`` keeps
the complete lines of the images done before.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from pathlib import Path
from typing import Any, NoReturn

import cv2
import numpy as np

from edge.process import run_command

EXIT_FAILED = 1
EXIT_USAGE = 2


def collect_images(args: list[Path]) -> tuple[list[Path], list[str]]:
    """Image paths from files and folders; and the problems found (missing paths, empty folders)."""
    from edge.source import IMAGE_EXTENSIONS, natural_key

    files: list[Path] = []
    problems: list[str] = []
    for a in args:
        if a.is_dir():
            found = sorted((p for p in a.iterdir() if p.is_file() and not p.name.startswith(".")
                            and p.suffix.lower() in IMAGE_EXTENSIONS), key=lambda p: natural_key(p.name))
            if not found:
                problems.append(f"{a}: no image files in this folder")
            files.extend(found)
        elif a.is_file() and a.suffix.lower() == ".mcap":
            from edge.record import recorded_images
            from edge.source import SourceError

            try:
                files.extend(recorded_images(a))  # path-like: name, stem, read_bytes()
            except SourceError as e:
                problems.append(f"{e}")
        elif a.is_file():
            files.append(a)
        else:
            problems.append(f"{a}: no such file or folder")
    return files, problems


def row_record(rows: list[Any]) -> list[dict[str, Any]]:
    return [{"points": [[round(float(x), 2), round(float(y), 2)] for x, y in r.points],
             "confidence": round(float(r.confidence), 4), "angle_deg": round(float(r.angle_deg), 3),
             "curved": bool(r.curved)} for r in rows]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="edge-detect", description="Row masks and rows for still images.")
    ap.add_argument("inputs", nargs="+", type=Path, metavar="IMAGES_OR_DIRS")
    ap.add_argument("--out", required=True, type=Path, help="output folder (masks and rows.jsonl)")
    ap.add_argument("--model", type=Path, help="ONNX model (default: the config's)")
    ap.add_argument("--mode", choices=["tiles", "squash"], help="tiling mode (default: the config's)")
    ap.add_argument("--config", type=Path, help="TOML config file")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)

    from edge.config import ConfigError, load_config
    from edge.evidence import frame_quality
    from edge.inference import ModelError
    from edge.pipeline import Pipeline
    from edge.rows import MaskError
    from edge.source import BadFrame, decode_image
    from edge.tiling import TilingError

    over: dict[str, Any] = {}
    if args.model is not None:
        over["model"] = {"path": str(args.model)}
    if args.mode is not None:
        over["tiling"] = {"mode": args.mode}
    try:
        cfg = load_config(args.config, overrides=over)
        pipe = Pipeline(cfg)
    except (ConfigError, ModelError) as e:
        print(f"edge-detect: {str(e).splitlines()[0] if isinstance(e, ModelError) else e}", file=sys.stderr)
        return EXIT_USAGE
    files, problems = collect_images(args.inputs)
    for p in problems:
        print(f"edge-detect: {p}", file=sys.stderr)
    if not files:
        print("edge-detect: no images to process", file=sys.stderr)
        return EXIT_USAGE
    try:
        args.out.mkdir(parents=True, exist_ok=True)
        jsonl = open(args.out / "rows.jsonl", "w", encoding="utf-8")  # noqa: SIM115 - closed below
    except OSError as e:
        print(f"edge-detect: {args.out}: cannot write output: {e.strerror or e}", file=sys.stderr)
        return EXIT_USAGE

    from tqdm import tqdm

    failed = len([p for p in problems if "no such file" in p])
    used: dict[str, int] = {}
    bar = tqdm(files, desc="edge-detect", unit="image", file=sys.stderr, leave=False,
               disable=args.no_progress or len(files) < 10)

    def fail(msg: str) -> None:
        nonlocal failed
        failed += 1
        tqdm.write(f"edge-detect: {msg}", file=sys.stderr)

    def out_fail(target: Path, e: OSError, done: int) -> int:
        bar.close()
        print(f"edge-detect: {target}: cannot write output: {e.strerror or e} "
              f"(stopped after {done} of {len(files)} images)", file=sys.stderr)
        return EXIT_USAGE

    done = 0
    jsonl_good = 0          # bytes of rows.jsonl holding complete lines
    jsonl_broken = False
    try:
        for path in bar:
            try:
                bgr = decode_image(path.read_bytes(), path.name)
            except OSError as e:
                fail(f"{path}: cannot read file: {e.strerror or e}")
                continue
            except BadFrame as e:
                fail(f"{path}: {e.reason}")
                continue
            h, w = bgr.shape[:2]
            try:
                probs, plan = pipe.tile_probs(bgr)
                full = pipe.stitch(probs, plan, (h, w))
                ww, wh = pipe.work_size(w, h)
                work = full if (wh, ww) == (h, w) else pipe.stitch(probs, plan, (wh, ww))
                quality = frame_quality(bgr, cfg.quality)
                # a frame unfit to look at (blank, black, saturated, no detail) shows no rows
                rows = [] if quality.verdict == "no_rows" else pipe.rows(work, (w, h))
            except (TilingError, MaskError) as e:
                fail(f"{path}: {e}")
                continue
            stem = path.stem
            used[stem] = used.get(stem, 0) + 1
            name = f"{stem}.png" if used[stem] == 1 else f"{stem}-{used[stem]}.png"
            mask = np.where(full >= pipe.threshold, 255, 0).astype(np.uint8)
            ok, png = cv2.imencode(".png", mask)
            if not ok:
                fail(f"{path}: cannot encode the mask as PNG")
                continue
            # written by Python, not cv2.imwrite: imwrite reports success on a full disk
            # (it leaves a 0-byte file), a Python write raises OSError
            target = args.out / name
            try:
                target.write_bytes(png.tobytes())
            except OSError as e:
                with contextlib.suppress(OSError):
                    target.unlink()
                return out_fail(target, e, done)
            line = json.dumps({"image": path.name, "mask": name, "width": w, "height": h,
                               "rows": row_record(rows),
                               "quality": {"verdict": quality.verdict, "reason": quality.reason}}) + "\n"
            try:
                jsonl.write(line)
                jsonl.flush()
            except OSError as e:
                jsonl_broken = True
                with contextlib.suppress(OSError):
                    target.unlink()
                return out_fail(args.out / "rows.jsonl", e, done)
            jsonl_good += len(line.encode("utf-8"))
            done += 1
    finally:
        bar.close()
        with contextlib.suppress(OSError):  # a failed flush is reported above, not again here
            jsonl.close()
        if jsonl_broken:  # drop a partly written last line
            with contextlib.suppress(OSError):
                os.truncate(args.out / "rows.jsonl", jsonl_good)
    return EXIT_FAILED if failed else 0


def cli() -> NoReturn:
    """``edge-detect``: :func:`main`, leaving through :func:`edge.process.run_command` (a thread still
    inside OpenCV at exit cannot abort the process; Ctrl-C is one line and status 130)."""
    run_command(main, "edge-detect")


if __name__ == "__main__":
    cli()
