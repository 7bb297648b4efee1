#!/bin/bash
# One timed run of the 24-hour 1 kHz `simulate` benchmark (BENCHMARKS.md, `simulate`):
#   scripts/bench_simulate.sh BINARY LABEL
# writes bench-data/sim-out (git-ignored), prints wall, CPU, peak RSS, the load average before
# and after, the log's size and MD5 (the same bytes before and after a change), then removes it.
set -euo pipefail
B=$1
D=${BENCH_DIR:-bench-data}/sim-out
rm -rf "$D"
sync
L0=$(cut -d' ' -f1 /proc/loadavg)
/usr/bin/time -f "$2 wall %e s user %U sys %S maxrss %M KB" "$B" simulate --preset cvg43-paper \
    --rate-hz 1000 --power-ons 1 --cycles 81 -o "$D" > /dev/null
echo "  load $L0 -> $(cut -d' ' -f1 /proc/loadavg), $(stat -c %s "$D/power-on-1.csv") bytes, md5 $(md5sum < "$D/power-on-1.csv" | cut -c1-12)"
rm -rf "$D"
