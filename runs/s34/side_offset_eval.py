"""Where a model puts the side rows against the labels, per data set (issue 15, round 32; a one-off analysis).

    python runs/s34/side_offset_eval.py NAME=MODEL.onnx ... > runs/s34/side-offset-eval.txt

For every label row that is not the centre row (more than half a spacing from the image centre at that height),
at y = 320, 400 and 480 of 512, the nearest predicted row's x minus the label's (pairs within 0.3 spacing),
signed + outward (away from the image centre) and divided by the local label spacing; the median over CRDLD val
(every 2nd image), CRDLD train (every 6th), four of the suite's rendered sets (ground-line labels) and 60
training renders (render-dr1); in brackets the number of row points. A model that follows the plants sits
outward of a ground-line label by the leaves' parallax. Prints one line per model. Repository root, venv active.
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from edge.config import load_config  # noqa: E402
from export.data import list_labelled  # noqa: E402
from lab import metrics  # noqa: E402
from lab.evaluate import Evaluator  # noqa: E402

RENDERED = ("lettuce", "maize", "beet-late", "dense-weeds")
YS = (320.0, 400.0, 480.0)


def sets() -> list[tuple[str, list]]:
    out = [("val", list(list_labelled(Path("../shared/crdld/val")))[::2]),
           ("train", list(list_labelled(Path("../shared/crdld/train")))[::6])]
    out += [(p, list(list_labelled(Path(f"/work/data/suite-render/{p}-20261215-20")))) for p in RENDERED]
    return out + [("dr-train", list(list_labelled(Path("/work/data/render-dr1")))[:60])]


def outward_offsets(gt: list, rows: list) -> list[float]:
    """Signed outward offsets / spacing of the predicted rows nearest each side label row, at YS."""
    out = []
    for y in YS:
        xg = np.array([float(g.x_at(y)) for g in gt])
        xp = np.array([float(r.x_at(y)) for r in rows])
        ok = (xg > 0) & (xg < 511)
        if ok.sum() < 2:
            continue
        sp = float(np.median(np.diff(np.sort(xg[ok]))))
        for g in xg[ok]:
            if abs(g - 255.5) < 0.5 * sp:
                continue
            dx = float(xp[np.argmin(np.abs(xp - g))] - g)
            if abs(dx) < 0.3 * sp:
                out.append(dx * np.sign(g - 255.5) / sp)
    return out


def run(model: str) -> dict[str, tuple[float, int]]:
    ev = Evaluator(load_config(None, overrides={"model": {"path": model}}), ["tiles"], False, 512, 16 / 9)
    res = {}
    for name, pairs in sets():
        offs: list[float] = []
        for ip, lp in pairs:
            img = cv2.resize(cv2.imread(str(ip)), (512, 512), interpolation=cv2.INTER_AREA)
            gt = metrics.gt_rows_from_label((cv2.resize(cv2.imread(str(lp), 0), (512, 512)) > 127).astype(np.uint8))
            _, rows, _ = ev.predict(img)["unet-tiles"]
            if len(gt) >= 2 and rows:
                offs += outward_offsets(gt, rows)
        res[name] = (float(np.median(offs)), len(offs))
    return res


if __name__ == "__main__":
    for arg in sys.argv[1:]:
        name, _, path = arg.partition("=")
        r = run(path)
        print(name.ljust(12), " ".join(f"{k} {v:+.3f} ({n})" for k, (v, n) in r.items()), flush=True)
