"""Issue 19: the closed-loop runs with rows.track (runs/sim/track-*.json) beside the same runs of the
shipped model before it (runs/sim/wise-*.json, full search on every frame), one line each.

    python runs/track/sim_compare.py > runs/track/sim-compare.md
"""

from __future__ import annotations

import json
from pathlib import Path

SIM = Path(__file__).resolve().parents[1] / "sim"


def _line(s: dict) -> str:
    if s["headland"]:
        e = s["end_of_row"] or {}
        return (f"stop error {e.get('stop_error_m')} m, first seen {e.get('first_detected_m_before_end')} m before, "
                f"false alarms {e.get('false_alarms')}")
    return f"xte p95 {s['cross_track_cm']['p95']:.2f} cm, heading RMS {s['heading_deg']['rms']:.2f} deg"


def main() -> None:
    print("| run | full search (wise-) | rows.track (track-) | followed |")
    print("|---|---|---|---|")
    for p in sorted(SIM.glob("track-*.json")):
        name = p.stem[len("track-"):]
        t = json.loads(p.read_text())
        w = SIM / f"wise-{name}.json"
        old = _line(json.loads(w.read_text())) if w.is_file() else "-"
        share = t.get("rows_followed_share")
        print(f"| {name} | {old} | {_line(t)} | {'-' if share is None else f'{100 * share:.0f} %'} |")


if __name__ == "__main__":
    main()
