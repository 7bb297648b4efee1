#!/usr/bin/env bash
# The `process` ingest benchmark of BENCHMARKS.md ("Round two, part 2"), all in one session:
# the machine's state, the limit rows (`cat` warm, `wc -l`), the binaries given (alternated, so
# that the load hits them alike), and pandas `read_csv` + the per-dwell means. Each run prints
# wall, user and system seconds and the peak RSS; each binary's JSON goes through md5sum, so that
# a changed output shows.
#
# Usage: scripts/bench_ingest.sh LOG.csv RUNS PYTHON BINARY...
#   LOG.csv  e.g. the 2e7-row log of
#            `cargo run --release -p gyrocompass-io --example make_big_log -- LOG.csv 5.555556 1000`
#   RUNS     runs of each command (take the best: the machine is shared)
#   PYTHON   a python with numpy and pandas (e.g. /tmp/venv-bench/bin/python), or `-` for none
#   BINARY   gyrocompass binaries, e.g. a copy of the old build and target/release/gyrocompass
set -euo pipefail
log=$1
runs=$2
python=$3
shift 3
here=$(cd "$(dirname "$0")" && pwd)
fmt='%e s wall, %U user, %S sys, %M KB'
echo "date: $(date -u '+%Y-%m-%d %H:%M:%S UTC'), nproc: $(nproc), $(uptime | sed 's/.*load/load/')"
echo "log: $log, $(wc -c < "$log") bytes"
cat "$log" > /dev/null
for _ in $(seq "$runs"); do
  /usr/bin/time -f "cat:    $fmt" cat "$log" > /dev/null
  /usr/bin/time -f "wc -l:  $fmt" wc -l "$log" > /dev/null
done
for _ in $(seq "$runs"); do
  for bin in "$@"; do
    md5=$( { /usr/bin/time -f "$bin: $fmt" "$bin" process "$log" --format json | md5sum; } 2>&1)
    echo "$md5" | tr '\n' ' ' | sed 's/  -//'
    echo
  done
done
if [ "$python" != "-" ]; then
  for _ in $(seq "$runs"); do
    /usr/bin/time -f "pandas: $fmt" "$python" "$here/bench_pandas.py" "$log"
  done
fi
echo "end: $(uptime | sed 's/.*load/load/')"
