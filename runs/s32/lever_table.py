"""Round 27's ablation as a markdown table: each lever's run beside the control, every figure read from the files
runs/candidates/score.sh wrote (val metrics.json, greyscale val and fixtures reports, the 20-image suite, the
row-end leak).

    python3 runs/s32/lever_table.py abl-base abl-render abl-pseudo abl-aug abl-distill abl-all ctx4-s32

The first name is the control: the last columns give each run's change against it (val CRDA, real-image suite
mean, rendered suite mean). "fails" as runs/candidates/compare.py counts them.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "candidates"))
from compare import crda_table, is_fail  # noqa: E402  (runs/candidates/compare.py: the rounds' suite table)


def _table_crda(path: Path) -> float:
    """CRDA of the model row in a report's '### all' table (edge-eval's text output)."""
    rows = [r for r in path.read_text().split("### all")[1].splitlines() if r.startswith("| unet")]
    return float(rows[0].split("|")[7])


def _suite(path: Path) -> tuple[float, float, int]:
    """(real-image mean, rendered mean, fails) of an edge-suite suite.json."""
    table = crda_table(json.loads(path.read_text()))
    real = [v for c, (v, _) in table.items() if not c.startswith(("render:", "crop:", "soil:"))]
    ren = [v for c, (v, _) in table.items() if c.startswith("render:")]
    fails = sum(is_fail(c, v, base) for c, (v, base) in table.items() if not c.startswith(("crop:", "soil:")))  # issue 15's
    return float(np.mean(real)), float(np.mean(ren)), fails  # conditions only: the held-out crops are reported apart


def _leak(path: Path) -> str:
    rows = [r for r in path.read_text().splitlines() if r.startswith("| ") and not r.startswith("| model")]
    return rows[-1].split("|")[3].strip() if rows else "n/a"


def row(name: str) -> dict:
    d = Path("runs/candidates") / name
    v = json.loads((d / "eval-val" / "metrics.json").read_text())["tables"]["all"]["unet-tiles"]
    real, ren, fails = _suite(d / "suite" / "suite.json")
    held = d / "suite-heldout" / "suite.json"  # (from round 31) the held-out crops: runs/s34/heldout.sh, or the suite
    held_crda = {c: v for c, (v, _) in crda_table(json.loads((held if held.is_file() else d / "suite" / "suite.json")
                                                             .read_text())).items() if c.startswith("crop:")}
    return {"name": name, "crda": v["crda"], "p": v["row_precision"], "r": v["row_recall"],
            "hit": v["centre_hit_rate"], "angle": v["centre_angle_err_deg"],
            "grey": _table_crda(d / "eval-val-grey.txt"), "fix": _table_crda(d / "eval-fixtures.txt"),
            "real": real, "ren": ren, "fails": fails, "leak": _leak(d / "row-end-leak.txt"),
            "held": " / ".join(f"{held_crda[c]:.3f}" for c in ("crop:onion", "crop:brassica") if c in held_crda) or "-"}


def main(names: list[str]) -> None:
    rows = [row(n) for n in names]
    c = rows[0]
    print("| run | val CRDA | val P / R | centre hit / angle | greyscale val | fixtures | suite real mean | "
          "suite rendered mean | fails | row-end leak | held-out onion / brassica | vs control: val / real / rendered |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        delta = "-" if r is c else (f"{r['crda'] - c['crda']:+.3f} / {r['real'] - c['real']:+.3f} / "
                                    f"{r['ren'] - c['ren']:+.3f}")
        print(f"| `{r['name']}` | {r['crda']:.3f} | {r['p']:.3f} / {r['r']:.3f} | {r['hit']:.3f} / {r['angle']:.2f} deg | "
              f"{r['grey']:.3f} | {r['fix']:.3f} | {r['real']:.3f} | {r['ren']:.3f} | {r['fails']} | {r['leak']} | {r['held']} | {delta} |")


if __name__ == "__main__":
    main(sys.argv[1:])
