"""Summary of the ship_grid.sh runs (prefix wise-) beside the same runs with the previous model.

    python runs/sim/ship_summary.py > runs/sim/ship-summary.md
"""
import json
from pathlib import Path

here = Path(__file__).parent
print("| run | model | xte p95 cm | heading RMS deg | left row | stop_error_m | false_alarms | first detected m | dist err m |")
print("|---|---|---|---|---|---|---|---|---|")
for p in sorted(here.glob("wise-*.json")):
    name = p.stem.removeprefix("wise-")
    old = {"straight-s1": "straight-seed1", "curved30-s1": "curved30-seed1"}.get(name, name)
    for model, q in (("ctx4", here / f"{old}.json"), ("wise", p)):
        if not q.exists():
            continue
        s = json.loads(q.read_text())
        e = s.get("end_of_row") or {}
        f = (lambda k: "" if e.get(k) is None else f"{e[k]:.3f}" if isinstance(e[k], float) else str(e[k]))
        print(f"| {name} | {model} | {s['cross_track_cm']['p95']:.2f} | {s['heading_deg']['rms']:.2f} | "
              f"{'at ' + str(s['left_row_at_m']) + ' m' if s['left_row'] else 'never'} | {f('stop_error_m')} | "
              f"{f('false_alarms')} | {f('first_detected_m_before_end')} | {f('distance_estimate_error_m')} |")
