"""Summary of the ship_grid.sh runs (prefix NEW-, default wise) beside the same runs of the model
before it (prefix OLD-; default: ctx4's runs, which have no prefix).

    python runs/sim/ship_summary.py [NEW [OLD]] > runs/sim/ship-summary.md
"""
import json
import re
import sys
from pathlib import Path

here = Path(__file__).parent


def _fmt(e: dict, k: str) -> str:
    return "" if e.get(k) is None else f"{e[k]:.3f}" if isinstance(e[k], float) else str(e[k])


new = sys.argv[1] if len(sys.argv) > 1 else "wise"
old_p = sys.argv[2] if len(sys.argv) > 2 else None
print("| run | model | xte p95 cm | heading RMS deg | left row | stop_error_m | false_alarms | first detected m | dist err m |")
print("|---|---|---|---|---|---|---|---|---|")
for p in sorted(here.glob(f"{new}-*.json")):
    name = p.stem.removeprefix(f"{new}-")
    if old_p:
        before = (old_p, here / f"{old_p}-{name}.json")
    else:
        # ctx4's straight and curved runs are named <kind>-seed<N>, the rest like the new ones
        before = ("ctx4", here / (re.sub(r"^(straight|curved30)-s(\d+)$", r"\1-seed\2", name) + ".json"))
    for model, q in (before, (new, p)):
        if not q.exists():
            continue
        s = json.loads(q.read_text())
        e = s.get("end_of_row") or {}
        print(f"| {name} | {model} | {s['cross_track_cm']['p95']:.2f} | {s['heading_deg']['rms']:.2f} | "
              f"{'at ' + str(s['left_row_at_m']) + ' m' if s['left_row'] else 'never'} | {_fmt(e, 'stop_error_m')} | "
              f"{_fmt(e, 'false_alarms')} | {_fmt(e, 'first_detected_m_before_end')} | {_fmt(e, 'distance_estimate_error_m')} |")
