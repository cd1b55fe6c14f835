"""Row-ends stage, old vs new, interleaved frame by frame in ONE process (issue 19, item 1).

    python runs/row_ends_ab.py [--base 875218d] [--replay fixtures/frames] [--extra DIR] [--headland 30]
                               [--rounds 3] [--full-size] [--exhaustive] [--json OUT]

The old runtime is ``git archive <base> edge`` imported as ``edge_old`` (as runs/speed_ab.py does).
Every frame (fixtures: 1280x720 JPEGs, with the fixtures' D435i intrinsics and camera mount, 0.6 m
high and 25 deg down, so the stage runs; image replays carry no intrinsics and skip it) goes once through the NEW pipeline's front and rows; then the
row-ends stage runs on the same working mask and rows, alternating:

  old  ``edge_old`` ``Pipeline.row_ends``: ``plant_map`` (the frame area-resized to the working size,
       float32 excess green) + ``find_row_ends`` (a Python walk on float mask slices)
  new  ``Pipeline.row_ends`` with the tile stage's resized frame (``Front.scaled``): ``green_map``
       (int16 sign test) + ``find_row_ends`` (the walk on packed bits, green by running counts)

Reported: thread CPU and wall medians per frame, and whether every RowEnd of every frame is
identical (every field equal: every float the same bit for bit). The fixtures show no row end (their
view reaches ~4 m); ``--headland N`` adds N frames rendered in this process by ``lab.render`` (three
fields whose rows end 5-7 m ahead, the robot driving up to the end; deterministic) where the rows do
end in view. ``--full-size``: frames decoded
whole (1280x720, the live camera's size) instead of reduced. ``--exhaustive``: ``green_map`` against
``plant_map >= 0.5`` on all 2^24 BGR colours.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "runs"))

from speed_ab import ab, med, old_package  # noqa: E402


def exhaustive_green() -> int:
    """Colours where ``green_map`` and ``plant_map >= 0.5`` disagree (all 2^24 BGR triples)."""
    from edge.row_ends import green_map, plant_map

    v = np.arange(256, dtype=np.uint8)
    bad = 0
    for b in range(256):  # one 256x256 image per blue level (g along y, r along x)
        img = np.empty((256, 256, 3), np.uint8)
        img[..., 0] = b
        img[..., 1] = v[:, None]
        img[..., 2] = v[None, :]
        bad += int(np.count_nonzero(green_map(img) != (plant_map(img, (256, 256)) >= 0.5)))
    return bad


def render_headland(out: Path, n: int) -> list[Path]:
    """n JPEG frames (1280x720, quality 85) of three fields whose rows end 6, 5 and 7 m on, the camera
    driving from 0 m to 0.5 m before the end (lab.render, seeds 0-2)."""
    import cv2

    from edge.camera import d435i_intrinsics
    from lab.render import CRDLD_MOUNT, Field, FieldParams, FieldRenderer, Pose

    out.mkdir(parents=True, exist_ok=True)
    intr = d435i_intrinsics(1280, 720)
    files: list[Path] = []
    per = max(1, -(-n // 3))
    for seed, end in ((0, 6.0), (1, 5.0), (2, 7.0)):
        r = FieldRenderer(Field(FieldParams(row_end_s=end), seed=seed), intr, CRDLD_MOUNT)
        for s in np.linspace(0.0, end - 0.5, per):
            if len(files) == n:
                break
            p = out / f"h{len(files):04d}.jpg"
            cv2.imwrite(str(p), r.render(Pose(float(s), 0.02, 0.03), frame=len(files)).bgr,
                        [cv2.IMWRITE_JPEG_QUALITY, 85])
            files.append(p)
    return files


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", default="875218d", help="git revision of the old runtime")
    ap.add_argument("--replay", type=Path, default=ROOT / "fixtures" / "frames")
    ap.add_argument("--extra", type=Path, action="append", default=[],
                    help="more image folders (frames taken as 16:9 D435i views; first --extra-n images)")
    ap.add_argument("--extra-n", type=int, default=60)
    ap.add_argument("--headland", type=int, default=30, help="frames rendered with the rows ending in view")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--full-size", action="store_true", help="decode frames whole (no reduced decode)")
    ap.add_argument("--exhaustive", action="store_true", help="green_map vs plant_map on all 2^24 colours")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="row-ends-ab-"))
    old_package(args.base, tmp)

    import edge_old.pipeline as opl
    from edge_old.config import Config as OConfig

    import edge.pipeline as npl
    from edge.camera import d435i_intrinsics
    from edge.config import Config
    from edge.source import Frame, decode_image

    files = sorted(p for p in args.replay.iterdir() if p.suffix.lower() in (".jpg", ".jpeg", ".png"))
    if args.headland > 0:
        files += render_headland(tmp / "headland", args.headland)
    for d in args.extra:
        files += sorted(p for p in d.iterdir() if p.suffix.lower() in (".jpg", ".jpeg", ".png"))[:args.extra_n]
    mount = {"steering": {"mount": {"height_m": 0.6, "pitch_deg": 25.0}}}  # the fixtures' and the renders' camera: 0.6 m high, 25 deg down
    po, pn = opl.Pipeline(OConfig.model_validate(mount)), npl.Pipeline(Config.model_validate(mount))
    report: dict = {"base": args.base, "frames": len(files), "rounds": args.rounds, "full_size": args.full_size,
                    "load_1min_start": os.getloadavg()[0]}
    items = []
    for i, f in enumerate(files):
        bgr = decode_image(f.read_bytes(), f.name, need=None if args.full_size else pn.decode_need)
        h, w = bgr.shape[:2]
        intr = d435i_intrinsics(1280, 720) if abs(w / h - 16 / 9) < 0.02 else d435i_intrinsics(w, h)
        fr = Frame(seq=i, stamp_ns=i * 33_333_333, bgr=bgr, depth=None, intrinsics=intr, name=f.name)
        front = pn.front(fr)
        rows = pn.rows(front.mask, (w, h))
        items.append((fr, front, rows))
    report["frame_size"] = list(items[0][0].bgr.shape[1::-1])
    report["rows_per_frame"] = float(np.mean([len(it[2]) for it in items]))

    def old(it):
        return po.row_ends(it[1].mask, it[2], it[0])

    def new(it):
        return pn.row_ends(it[1].mask, it[2], it[0], it[1].scaled)

    outs_o, outs_n = [old(it) for it in items], [new(it) for it in items]
    def fields(ends):  # RowEnds of the two runtimes are different classes: compare their fields
        return None if ends is None else [None if e is None else dataclasses.astuple(e) for e in ends]

    differ = sum(1 for a, b in zip(outs_o, outs_n, strict=True) if fields(a) != fields(b))
    ends = sum(1 for o in outs_n if o for e in o if e is not None and e.end)
    t = ab(old, new, items, args.rounds)
    report["row_ends"] = {"old_cpu_ms": med(t["a_cpu"]), "new_cpu_ms": med(t["b_cpu"]),
                          "old_wall_ms": med(t["a_wall"]), "new_wall_ms": med(t["b_wall"]),
                          "frames_with_different_ends": differ, "row_ends_seen": ends}
    if args.exhaustive:
        report["green_map_colours_differing"] = exhaustive_green()
    report["load_1min_end"] = os.getloadavg()[0]
    r = report["row_ends"]
    print(f"row_ends old ({args.base}) vs new, {len(files)} frames {report['frame_size']} x {args.rounds} rounds, "
          f"{report['rows_per_frame']:.2f} rows/frame, load {report['load_1min_start']:.1f} -> "
          f"{report['load_1min_end']:.1f}")
    print(f"thread cpu {r['old_cpu_ms']:.2f} -> {r['new_cpu_ms']:.2f} ms ({r['new_cpu_ms'] / r['old_cpu_ms']:.2f}x), "
          f"wall {r['old_wall_ms']:.2f} -> {r['new_wall_ms']:.2f} ms; frames whose ends differ: "
          f"{r['frames_with_different_ends']} of {len(files)} ({ends} row ends seen)")
    if args.exhaustive:
        print(f"green_map vs plant_map >= 0.5 over all 2^24 colours: {report['green_map_colours_differing']} differ")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
