"""The issue-18 table from runs/sim/eor-runs.log (the latest line per run) and the JSON it names: python runs/sim/eor_table.py > runs/sim/eor-table.md
Columns after '|' of 'rows only, after 5 m' leave out the start transient (3 deg, 5 cm start error) and the headland."""
import json
import math
import re
import subprocess
from pathlib import Path

here = Path(__file__).parent


def code_version(commit: str) -> str:
    """The last commit that changed edge/ or lab/ at ``commit`` (the code the run ran), '+dirty' kept."""
    rev, dirty = commit.removesuffix("+dirty"), commit.endswith("+dirty")
    if rev == "-":
        return "-"
    out = subprocess.run(["git", "log", "-1", "--format=%h", rev, "--", "edge", "lab"], cwd=here.parent.parent,
                         capture_output=True, text=True).stdout.strip()
    return (out or rev) + ("+dirty" if dirty else "")


print("| command | xte p95 cm | heading RMS deg | xte p95 / heading RMS after 5 m | left row | stopped early | "
      "detected | first detected m before end | stop_error_m | false_alarms | dist err m (2-5 m) | check | wall s | code |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
last: dict[str, str] = {}  # the latest log line per run (a rerun replaces the earlier line)
for line in (here / "eor-runs.log").read_text().splitlines():
    if line.strip():
        last.pop(line.split()[0], None)
        last[line.split()[0]] = line
for line in last.values():
    name, rc, wall = line.split()[:3]
    cmd = re.search(r"(edge-sim .*?) --json", line).group(1)
    p = here / f"{name}.json"
    if not p.exists():
        print(f"| `{cmd}` | {rc}, no JSON |")
        continue
    s = json.loads(p.read_text())
    code = code_version((re.search(r" commit=(\S+)", line) or re.match("(-)", "-")).group(1))
    check = line.split(" :: ")[1].strip() if line.count(" :: ") >= 2 else "-"
    e = s.get("end_of_row") or {}
    tr = [q for q in s["trace"] if q["s_m"] > 5 and (q["true_distance_m"] is None or q["true_distance_m"] > 0)]
    h = math.sqrt(sum(q["heading_deg"] ** 2 for q in tr) / len(tr))
    x = sorted(abs(q["cross_track_cm"]) for q in tr)[int(0.95 * len(tr))]
    early = (not s["headland"]) and s["distance_m"] < s["requested_distance_m"] - 0.5
    g = lambda k, e=e: e.get(k, "-")  # noqa: E731
    print(f"| `{cmd}` | {s['cross_track_cm']['p95']} | {s['heading_deg']['rms']} | {x:.2f} / {h:.2f} | {s['left_row']} | "
          f"{early} | {g('detected')} | {g('first_detected_m_before_end')} | {g('stop_error_m')} | {g('false_alarms')} | "
          f"{g('distance_estimate_error_m')} | {check} | {wall.split('=')[1]} | {code} |")
