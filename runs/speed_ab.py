"""Old vs new runtime, interleaved frame by frame in ONE process (issue 19): what each change is worth.

    python runs/speed_ab.py --base ff195fa [--replay fixtures] [--rounds 3] [--json OUT]

The old runtime is ``git archive <base> edge`` imported as ``edge_old`` (its imports rewritten), so
old and new share the process, the model file and the machine's load: on a shared 2-core machine
only such ratios mean anything. Every measurement alternates old/new (order flipped each round).

Rows of the table (each the median over frames; "cpu" = thread CPU time, "wall" = perf_counter):
  rows       extract_rows on the same working masks (stitched by the new pipeline), old vs new;
             also whether the rows are identical (same count, max |difference| of every field)
  preprocess tiles -> model input, old formula vs cv2.LUT into a reused buffer (bit-identical?)
  decode     JPEG bytes -> the model's tiles: full decode + resize vs reduced decode + resize
  end to end decode + Pipeline.process, old runtime vs new runtime, per stage and overhead share
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def old_package(base: str, into: Path) -> None:
    """``edge`` at git revision ``base`` as package ``edge_old`` under ``into``."""
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", base, "edge"], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=tar, check=True)
    (into / "edge").rename(into / "edge_old")
    for p in (into / "edge_old").rglob("*.py"):
        s = p.read_text()
        s = re.sub(r"\bfrom edge(\.|\s)", r"from edge_old\1", s)
        s = re.sub(r"\bimport edge\.", "import edge_old.", s)
        p.write_text(s)
    sys.path.insert(0, str(into))


def med(v: list[float]) -> float:
    return float(np.median(v)) * 1e3


def ab(fa, fb, items, rounds: int) -> dict[str, list[float]]:
    """Alternate fa(item) and fb(item), order flipped every round: wall and thread CPU, s."""
    out = {"a_wall": [], "b_wall": [], "a_cpu": [], "b_cpu": []}
    for r in range(rounds):
        for it in items:
            for which in ("ab" if r % 2 == 0 else "ba"):
                f = fa if which == "a" else fb
                t, c = time.perf_counter(), time.thread_time()
                f(it)
                out[f"{which}_cpu"].append(time.thread_time() - c)
                out[f"{which}_wall"].append(time.perf_counter() - t)
    return out


def same_rows(a, b) -> tuple[int, float]:
    """(frames whose rows differ in count or kind, max |difference| of points/angle/x/confidence)."""
    n_diff, worst = 0, 0.0
    for ra, rb in zip(a, b, strict=True):
        if len(ra) != len(rb) or any(x.points.shape != y.points.shape or x.curved != y.curved for x, y in zip(ra, rb, strict=True)):
            n_diff += 1
            continue
        for x, y in zip(ra, rb, strict=True):
            worst = max(worst, float(np.abs(x.points - y.points).max()), abs(x.angle_deg - y.angle_deg),
                        abs(x.x_bottom - y.x_bottom), abs(x.confidence - y.confidence))
    return n_diff, worst


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", default="ff195fa", help="git revision of the old runtime")
    ap.add_argument("--replay", type=Path, default=ROOT / "fixtures" / "frames")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--intrinsics", action="store_true",
                    help="end to end: frames carry the fixtures' D435i intrinsics (the row-ends stage runs, as "
                         "with a camera)")
    ap.add_argument("--skip-parts", action="store_true", help="only the end-to-end comparison")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="speed-ab-"))
    old_package(args.base, tmp)

    import edge_old.inference as oinf
    import edge_old.pipeline as opl
    import edge_old.source as osrc
    from edge_old.config import Config as OConfig
    from edge_old.rows import extract_rows as o_extract

    import edge.inference as ninf
    import edge.pipeline as npl
    import edge.source as nsrc
    from edge.config import Config
    from edge.rows import extract_rows as n_extract
    from edge.source import Frame
    from edge.tiling import cut_tiles

    files = sorted(p for p in args.replay.iterdir() if p.suffix.lower() in (".jpg", ".jpeg", ".png"))
    datas = [p.read_bytes() for p in files]
    # with --intrinsics, the fixtures' camera mount too (0.6 m high, 25 deg down)
    mount = {"steering": {"mount": {"height_m": 0.6, "pitch_deg": 25.0}}} if args.intrinsics else {}
    po, pn = opl.Pipeline(OConfig.model_validate(mount)), npl.Pipeline(Config.model_validate(mount))
    report: dict = {"base": args.base, "frames": len(files), "rounds": args.rounds, "load_1min_start": __import__("os").getloadavg()[0]}

    if not args.skip_parts:
        # rows on the same working masks
        frames_full = [nsrc.decode_image(d, p.name) for d, p in zip(datas, files, strict=True)]
        masks = [pn.mask(b) for b in frames_full]
        thr = pn.rows_threshold
        cfg_o, cfg_n = OConfig().rows, Config().rows
        n_diff, worst = same_rows([o_extract(m, cfg_o, thr) for m in masks], [n_extract(m, cfg_n, thr) for m in masks])
        t = ab(lambda m: o_extract(m, cfg_o, thr), lambda m: n_extract(m, cfg_n, thr), masks, args.rounds)
        report["rows"] = {"old_cpu_ms": med(t["a_cpu"]), "new_cpu_ms": med(t["b_cpu"]), "old_wall_ms": med(t["a_wall"]),
                          "new_wall_ms": med(t["b_wall"]), "frames_with_different_rows": n_diff, "max_abs_diff": worst}

        # preprocessing
        tiles = [cut_tiles(b, pn.plan(b.shape[1], b.shape[0]), out_side=pn.model.input_size) for b in frames_full]
        size = pn.model.input_size
        ident = all(np.array_equal(oinf.preprocess(x, size), ninf.preprocess(x, size)) for x in tiles)
        buf = [None]

        def new_pre(x):
            buf[0] = ninf.preprocess_into(x, size, buf[0])

        t = ab(lambda x: oinf.preprocess(x, size), new_pre, tiles, args.rounds)
        report["preprocess"] = {"old_cpu_ms": med(t["a_cpu"]), "new_cpu_ms": med(t["b_cpu"]), "bit_identical": bool(ident)}

        # decode (+ the resize to the model's tiles, which a reduced decode makes cheaper)
        def dec_old(d):
            b = osrc.decode_image(d, "f")
            opl.cut_tiles(b, po.plan(b.shape[1], b.shape[0]), out_side=size)

        def dec_new(d):
            b = nsrc.decode_image(d, "f", need=pn.decode_need)
            cut_tiles(b, pn.plan(b.shape[1], b.shape[0]), out_side=size)

        t = ab(dec_old, dec_new, datas, args.rounds)
        report["decode_and_tile"] = {"old_cpu_ms": med(t["a_cpu"]), "new_cpu_ms": med(t["b_cpu"]),
                                     "old_wall_ms": med(t["a_wall"]), "new_wall_ms": med(t["b_wall"])}

    # end to end: decode + process, old runtime vs new runtime, alternating per frame
    stages = ("decode", "quality", "tile", "infer", "stitch", "rows", "row_ends", "steering")
    from edge.camera import d435i_intrinsics

    intr = d435i_intrinsics(1280, 720) if args.intrinsics else None
    report["intrinsics"] = bool(args.intrinsics)
    per = {k: {s: [] for s in (*stages, "end_to_end")} for k in ("old", "new")}
    for r in range(args.rounds):
        for i, d in enumerate(datas):
            for k in (("old", "new") if (r + i) % 2 == 0 else ("new", "old")):
                t0 = time.perf_counter()
                if k == "old":  # a base with reduced decoding (after ff195fa) decodes as it would run
                    bgr = osrc.decode_image(d, files[i].name, need=getattr(po, "decode_need", None))
                    fr = osrc.Frame(seq=i, stamp_ns=i * 33_333_333, bgr=bgr, name=files[i].name, intrinsics=intr)
                    t1 = time.perf_counter()
                    res = po.process(fr)
                else:
                    bgr = nsrc.decode_image(d, files[i].name, need=pn.decode_need)
                    fr = Frame(seq=i, stamp_ns=i * 33_333_333, bgr=bgr, name=files[i].name, intrinsics=intr)
                    t1 = time.perf_counter()
                    res = pn.process(fr)
                t2 = time.perf_counter()
                per[k]["decode"].append(t1 - t0)
                per[k]["end_to_end"].append(t2 - t0)
                for s in stages[1:]:
                    per[k][s].append(res.timings_ms.get(s, 0.0) / 1e3)
    e2e = {}
    for k in per:
        p50 = {s: med(v) for s, v in per[k].items()}
        p50["overhead_share"] = (p50["end_to_end"] - p50["infer"]) / p50["end_to_end"]
        e2e[k] = p50
    report["end_to_end_p50_ms"] = e2e
    report["load_1min_end"] = __import__("os").getloadavg()[0]

    print(f"interleaved old ({args.base}) vs new, {len(files)} frames x {args.rounds} rounds, "
          f"load {report['load_1min_start']:.1f} -> {report['load_1min_end']:.1f}")
    r = report.get("rows")
    if r is not None:
        print_parts(report)
    print(f"{'stage p50 ms':<14}{'old':>9}{'new':>9}{'new/old':>9}")
    for s in (*stages, "end_to_end", "overhead_share"):
        o, n = e2e["old"][s], e2e["new"][s]
        print(f"{s:<14}{o:>9.3f}{n:>9.3f}{n / o if o else float('nan'):>9.2f}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


def print_parts(report: dict) -> None:
    r = report["rows"]
    print(f"rows        cpu {r['old_cpu_ms']:.2f} -> {r['new_cpu_ms']:.2f} ms ({r['new_cpu_ms'] / r['old_cpu_ms']:.2f}x)"
          f"   frames with different rows {r['frames_with_different_rows']}, max |diff| {r['max_abs_diff']:.2g}")
    r = report["preprocess"]
    print(f"preprocess  cpu {r['old_cpu_ms']:.2f} -> {r['new_cpu_ms']:.2f} ms ({r['new_cpu_ms'] / r['old_cpu_ms']:.2f}x)"
          f"   bit-identical {r['bit_identical']}")
    r = report["decode_and_tile"]
    print(f"decode+tile cpu {r['old_cpu_ms']:.2f} -> {r['new_cpu_ms']:.2f} ms ({r['new_cpu_ms'] / r['old_cpu_ms']:.2f}x)")


if __name__ == "__main__":
    sys.exit(main())
