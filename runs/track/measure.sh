#!/bin/bash
# Issue 19, rows.track: the measurements of docs/speed.md's fifth pass, in one go (venv active).
# Pauses nothing itself: run it on a quiet machine (the session paused its training and simulator
# jobs with SIGSTOP for the few minutes it takes). Outputs under runs/track/.
cd "$(dirname "$0")/../.." || exit 1
O=runs/track
uptime > $O/measure-uptime.txt
edge-bench --replay fixtures/stream/ --frames 60 --compare paper --json $O/bench-stream-paper.json --no-progress > $O/bench-stream-paper.txt 2>&1
edge-bench --replay fixtures/stream/ --frames 60 --config $O/track_off.toml --json $O/bench-stream-off.json --no-progress > $O/bench-stream-off.txt 2>&1
edge-bench --replay fixtures/stream/ --frames 60 --json $O/bench-stream-on.json --no-progress > $O/bench-stream-on.txt 2>&1
edge-bench --replay fixtures/ --frames 60 --compare paper --json $O/bench-fixtures-paper.json --no-progress > $O/bench-fixtures-paper.txt 2>&1
python $O/track_ab.py --fixtures fixtures/stream --laps 3 --json $O/ab-stream.json > /dev/null
python $O/track_ab.py --fixtures fixtures --laps 2 --json $O/ab-fixtures.json > /dev/null
uptime >> $O/measure-uptime.txt
