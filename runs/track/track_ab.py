"""Issue 19: the row stage's fast path (``rows.track``) against the full search, in one process.

Every fixture frame goes once through the model (one ``Pipeline.front``); its working mask then
goes to two row stages, interleaved: ``search`` (``rows.track = false``: the full search on every
frame) and ``track`` (the default: the previous frame's rows followed when this mask confirms
them). Both are scored against the fixtures' ground truth (``lab.metrics.row_scores`` on labels
drawn as ``edge-eval`` draws them) and timed (``time.perf_counter`` around ``Pipeline.rows``).
The replay runs ``--laps`` times over the 40 frames (frame seq keeps counting, so each lap's
first frame follows the last one's: a scene change the tracker must notice).

    python runs/track/track_ab.py [--fixtures fixtures] [--laps 3] [--fps 15] [--set rows.x=v ...]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2
import numpy as np

from edge.config import Config
from edge.pipeline import Pipeline
from edge.source import Frame
from lab.evaluate import fixture_items
from lab.metrics import gt_rows_from_label, row_scores


def _cfg(sets: list[str], track: bool) -> Config:
    raw: dict = {}
    for s in sets:
        key, val = s.split("=", 1)
        sec, name = key.split(".", 1)
        raw.setdefault(sec, {})[name] = json.loads(val)
    raw.setdefault("rows", {})["track"] = track
    return Config.model_validate(raw)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--fixtures", type=Path, default=Path("fixtures"))
    ap.add_argument("--laps", type=int, default=3)
    ap.add_argument("--fps", type=float, default=15.0)
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    items, cats, _ = fixture_items(a.fixtures)
    frames = [(cv2.imread(str(p), cv2.IMREAD_COLOR), gt_rows_from_label(lab), cats[p.name][0]) for p, lab in items]
    search = Pipeline(_cfg(a.set, False))
    track = Pipeline(_cfg(a.set, True), model=search.model)
    period = int(round(1e9 / a.fps))
    out = {"search": [], "track": []}
    src, why = [], []
    seq = 0
    for lap in range(a.laps):
        for bgr, gt, seg in frames:
            frame = Frame(seq=seq, stamp_ns=seq * period, bgr=bgr, name=f"{seq}")
            front = search.front(frame)
            h, w = bgr.shape[:2]
            order = (("search", search), ("track", track)) if seq % 2 == 0 else (("track", track), ("search", search))
            for name, pipe in order:
                t0 = time.perf_counter()
                rows = pipe.rows(front.mask, (w, h), frame)
                ms = (time.perf_counter() - t0) * 1e3
                s = row_scores(rows, gt, h, w)
                out[name].append({"lap": lap, "seq": seq, "seg": seg, "ms": ms, "crda": s.crda, "n": len(rows),
                                  "P": s.precision, "R": s.recall, "hit": s.centre_hit})
            src.append(track.rows_source)
            why.append(track.track_miss)
            seq += 1
    res = {}
    for name, recs in out.items():
        ms = np.array([r["ms"] for r in recs])
        crda = [r["crda"] for r in recs if r["crda"] is not None]
        res[name] = {"rows_ms_p50": float(np.median(ms)), "rows_ms_p95": float(np.percentile(ms, 95)),
                     "rows_ms_mean": float(ms.mean()), "crda": float(np.mean(crda)),
                     "P": float(np.mean([r["P"] for r in recs if r["P"] is not None])),
                     "R": float(np.mean([r["R"] for r in recs if r["R"] is not None])),
                     "hit": float(np.mean([bool(r["hit"]) for r in recs if r["hit"] is not None]))}
    tracked = np.array([s == "track" for s in src])
    res["tracked_share"] = float(tracked.mean())
    res["why"] = {k: why.count(k) for k in sorted(set(why))}
    segs_all = [r["seg"] for r in out["search"]]
    res["why_by_segment"] = {g: {k: sum(1 for w, sg in zip(why, segs_all) if sg == g and w == k) for k in sorted(set(why))}
                             for g in sorted(set(segs_all))}
    tms = np.array([r["ms"] for r in out["track"]])
    res["track_ms_p50_when_tracked"] = float(np.median(tms[tracked])) if tracked.any() else None
    res["ratio_rows_p50"] = res["track"]["rows_ms_p50"] / res["search"]["rows_ms_p50"]
    segs = sorted({r["seg"] for r in out["search"]})
    res["crda_by_segment"] = {g: {n: float(np.mean([r["crda"] for r in out[n] if r["seg"] == g and r["crda"] is not None]))
                                  for n in out} for g in segs}
    res["tracked_by_segment"] = {g: float(np.mean([t for t, r in zip(tracked, out["search"]) if r["seg"] == g])) for g in segs}
    big = [(s["seq"], s["seg"], round(s["crda"], 3), round(t["crda"], 3), s["n"], t["n"])
           for s, t in zip(out["search"], out["track"])
           if s["crda"] is not None and t["crda"] is not None and abs(s["crda"] - t["crda"]) > 0.02]
    res["frames_differing_by_more_than_0.02"] = big
    print(json.dumps(res, indent=1))
    if a.json:
        a.json.write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
