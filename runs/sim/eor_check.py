"""Check one issue-18 run against the limits; on a failure write its plot next to the JSON.

python runs/sim/eor_check.py runs/sim/NAME.json  -> prints 'PASS' or 'FAIL: why'; exit 0 either way.
Headland runs (``headland`` true): |stop_error_m| <= 0.20, false_alarms 0, first detected >= 2 m
before the end, distance estimate error <= 0.25 m. Other runs: cross-track p95 <= 3 cm, heading RMS
<= 1 deg, never leaving the row."""
import json
import sys
from pathlib import Path

from lab.sim import plot

p = Path(sys.argv[1])
s = json.loads(p.read_text())
why = []
if s["headland"]:
    e = s["end_of_row"] or {}
    if e.get("stop_error_m") is None or abs(e["stop_error_m"]) > 0.20:
        why.append(f"stop_error_m {e.get('stop_error_m')}")
    if e.get("false_alarms") != 0:
        why.append(f"false_alarms {e.get('false_alarms')}")
    if (e.get("first_detected_m_before_end") or 0) < 2.0:
        why.append(f"first detected {e.get('first_detected_m_before_end')} m before the end")
    if e.get("distance_estimate_error_m") is None or e["distance_estimate_error_m"] > 0.25:
        why.append(f"distance error {e.get('distance_estimate_error_m')} m")
else:
    if s["cross_track_cm"]["p95"] > 3.0:
        why.append(f"xte p95 {s['cross_track_cm']['p95']} cm")
    if s["heading_deg"]["rms"] > 1.0:
        why.append(f"heading rms {s['heading_deg']['rms']} deg")
if s["left_row"]:
    why.append(f"left the row at {s['left_row_at_m']} m")
if why:
    plot(s, p.with_suffix(".png"))
print("FAIL: " + "; ".join(why) if why else "PASS")
