"""Model CRDA per edge-suite condition, side by side, with the classical baseline of the first report.

    python runs/candidates/compare.py runs/suite-shipped/suite.json runs/candidates/*/suite/suite.json

"fails" counts the conditions that miss issue 15's suite targets: below the baseline's CRDA, below
0.65, or greyscale below 0.70 (the held-out crops, crop:*, are not issue 15's conditions and are not counted; nor,
to keep the count comparable with the reports made before them, the rendered sets on real soil, soil:*, which are
reported apart with how many are below the baseline). Then the mean and minimum CRDA over the conditions made from
real val images, over the rendered sets and (where the reports have them) over the rendered sets on real soil and
the held-out crops.
"""

import json
import sys

import numpy as np


def crda_table(summary: dict) -> dict[str, tuple[float | None, float | None]]:
    out = {}
    for c in summary["conditions"]:
        m = list(c["methods"].values())
        out[c["condition"]] = (m[0].get("crda"), m[-1].get("crda"))
    return out


def is_fail(condition: str, crda: float | None, baseline: float) -> bool:
    """Whether a model's CRDA misses issue 15's suite target for ``condition``."""
    return crda is not None and (crda < baseline or crda < 0.65 or (condition == "greyscale" and crda < 0.70))


def main(paths: list[str]) -> None:
    tables = [crda_table(json.load(open(p))) for p in paths]
    # runs/candidates/<name>/suite{,-full,-soil,-heldout}/suite.json -> <name>; runs/sNN/suite-full-<name>/suite.json -> <name>;
    # runs/<report>/suite.json -> <report>
    names = [q[-3] if len(q) >= 3 and q[-2].startswith("suite") and not q[-2].startswith("suite-full-")
             and q[-3] not in ("runs", "candidates") else q[-2]
             for q in (p.split("/") for p in paths)]
    names = [n.removeprefix("suite-full-") or n for n in names]
    print("condition".ljust(22), " ".join(n[:12].rjust(12) for n in names), "  baseline")
    fails = [0] * len(tables)
    for cond, (_, base) in tables[0].items():
        vals = [t.get(cond, (None, None))[0] for t in tables]
        for i, v in enumerate(vals):
            fails[i] += is_fail(cond, v, base) and not cond.startswith(("crop:", "soil:"))  # reported apart
        print(cond.ljust(22), " ".join(f"{v:12.3f}" if v is not None else "n/a".rjust(12) for v in vals), f"  {base:.3f}")
    print("fails".ljust(22), " ".join(f"{f:12d}" for f in fails))
    for n, t in zip(names, tables, strict=True):
        real = [v[0] for k, v in t.items() if not k.startswith(("render:", "crop:", "soil:"))]
        ren = [v[0] for k, v in t.items() if k.startswith("render:")]
        soil = [v[0] for k, v in t.items() if k.startswith("soil:") and v[0] is not None]
        soil_below = sum(v[0] < v[1] for k, v in t.items() if k.startswith("soil:") and v[0] is not None)
        held = [v[0] for k, v in t.items() if k.startswith("crop:") and v[0] is not None]
        def stat(v: list[float]) -> str:
            return f"mean {np.mean(v):.4f} min {min(v):.3f}" if v else "none"

        print(f"{n[:12].ljust(12)} real-image conditions: {stat(real)}; rendered: {stat(ren)}"
              + (f"; on real soil: {stat(soil)}, {soil_below} below the baseline" if soil else "")
              + (f"; held-out crops: {stat(held)}" if held else ""))


if __name__ == "__main__":
    main(sys.argv[1:])
