#!/usr/bin/env bash
# Byte-for-byte comparison of two `gyrocompass` binaries' `process` on many logs: the examples
# under several option sets, every fixture and bad log (strict and --lenient), simulated logs
# with runs, tilt, table angles, temperatures or without labels, and variants of a log in other
# layouts (CRLF, comments, ';', milliseconds, °/s, extra columns, a pipe). For each case the MD5
# of stdout, of stderr (with the binary's path replaced) and the exit status are compared; a
# difference prints the case and exits 1. Used to show that a speed-up changed no output.
#
# Usage: scripts/compare_process.sh OLD_BINARY NEW_BINARY [SCRATCH_DIR]
set -uo pipefail
old=$1
new=$2
scratch=${3:-$(mktemp -d)}
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here" || exit 2
mkdir -p "$scratch"
sim() { "$new" simulate --force -q "$@" > /dev/null 2>&1 || "$new" simulate --force "$@" > /dev/null; }
sim --preset cvg43-paper --seed 3 --cycles 3 --power-ons 2 -o "$scratch/sim"
sim --preset cvg43-paper --seed 4 --cycles 2 --single-file -o "$scratch/single"
sim --preset tactical-cvg --seed 5 --cycles 2 --no-labels -o "$scratch/nolabels"
sim --preset ideal --seed 6 --cycles 2 --table-angles --rate-hz 100 -o "$scratch/table"
sim --preset cvg43-paper --seed 7 --cycles 2 --tilt-sensor accelerometer -o "$scratch/tilt"
sim --preset cvg43-paper --seed 8 --cycles 2 --tilt-sensor inclinometer --no-temperature -o "$scratch/incl"
sim --preset tactical-cvg --seed 9 --cyclogram examples/carousel.cyclogram.toml -o "$scratch/carousel"
sim --preset cvg43-paper --seed 10 --cycles 2 --no-temperature --rate-hz 1000 -o "$scratch/khz"
base=$scratch/khz/power-on-1.csv
v=$scratch/variants
mkdir -p "$v"
sed 's/$/\r/' "$base" > "$v/crlf.csv"
awk 'NR % 97 == 0 { print "# a comment" } NR % 131 == 0 { print "" } { print }' "$base" > "$v/comments.csv"
tr ',' ';' < "$base" > "$v/semicolon.csv"
awk -F, '!/^[0-9]/ { print; next } { printf "%.6f,%s,%s\n", $1 * 1000, $2, $3 }' "$base" \
  | sed '0,/^time_s/s/^time_s/time_ms/' > "$v/ms.csv"
awk -F, '!/^[0-9]/ { print; next } { printf "%s,%.9f,%s\n", $1, $2 / 3600, $3 }' "$base" \
  | sed '0,/rate_dph/s/rate_dph/rate_dps/' > "$v/dps.csv"
awk -F, 'BEGIN { OFS = "," } /^#/ { print; next } /^time/ { print $0, "extra"; next } { print $0, NR }' "$base" > "$v/extra.csv"
awk 'NR == 5000 { print; print } { print }' "$base" > "$v/duplicate.csv"
awk -F, 'BEGIN { OFS = "," } NR == 7000 { $2 = "x" } NR == 9000 { $3 = "U9" } { print }' "$base" > "$v/badrows.csv"
awk -F, 'BEGIN { OFS = "," } NR == 8000 { $1 = $1 - 5 } { print }' "$base" > "$v/backwards.csv"
awk -F, 'BEGIN { OFS = "," } NR > 3 && NR % 5000 == 0 { next } { print }' "$base" > "$v/holes.csv"
awk -F, 'BEGIN { OFS = "," } NR > 2 && /^[0-9]/ { $2 = sprintf("%.12f", $2) } { print }' "$base" > "$v/longdigits.csv"
awk -F, 'BEGIN { OFS = "," } NR > 2 && /^[0-9]/ { $1 = sprintf("%.4f", $1 + 1734307200) } { print }' "$base" > "$v/epoch.csv"
fail=0
cases=0
run_case() {
  local name=$1
  shift
  local a b
  a=$( { "$old" "$@" 2> >(sed "s#$old#BIN#g" | md5sum > "$scratch/err.old"); echo "exit $?"; } | md5sum)
  sleep 0.05
  b=$( { "$new" "$@" 2> >(sed "s#$new#BIN#g" | md5sum > "$scratch/err.new"); echo "exit $?"; } | md5sum)
  sleep 0.05
  cases=$((cases + 1))
  if [ "$a" != "$b" ] || ! cmp -s "$scratch/err.old" "$scratch/err.new"; then
    echo "DIFFERS: $name: $*"
    fail=1
  fi
}
for opts in "" "--format json" "--reduction median" "--reduction trimmed" "--reduction mean" \
  "--estimator gls --noise examples/cvg43-paper.noise.toml --format json" "--series-gap 0.01 --format json" \
  "--time-unit ms --format json" "--rate-scale 1.5 --format json" "--rate-unit dps --format json"; do
  # shellcheck disable=SC2086
  run_case "example $opts" process examples/paper-campaign.csv $opts
done
for f in crates/gyrocompass/tests/fixtures/*.csv crates/gyrocompass/tests/bad/* crates/gyrocompass/tests/bad_corpus/*/*; do
  [ -f "$f" ] || continue
  run_case "$f" process "$f" --format json
  run_case "$f lenient" process "$f" --format json --lenient
done
run_case sim process "$scratch"/sim/power-on-*.csv --format json
run_case single process "$scratch/single/campaign.csv" --format json
run_case nolabels process "$scratch/nolabels/power-on-1.csv" --format json
run_case table process "$scratch/table/power-on-1.csv" --format json --segmentation table
run_case tilt process "$scratch/tilt/power-on-1.csv" --format json
run_case incl process "$scratch/incl/power-on-1.csv" --format json
run_case carousel process "$scratch/carousel/power-on-1.csv" --cyclogram examples/carousel.cyclogram.toml --format json
run_case khz process "$base" --format json
run_case khz-inferred process "$base" --format json --segmentation inferred
run_case khz-gap process "$base" --format json --max-gap 5
for f in "$v"/*.csv; do
  extra=()
  case $f in
    *semicolon*) extra=(--delimiter ';') ;;
    *ms.csv) extra=(--time-column time_ms --time-unit ms) ;;
  esac
  run_case "$f" process "$f" --format json "${extra[@]}"
  run_case "$f lenient" process "$f" --format json --lenient "${extra[@]}"
done
for bin in "$old" "$new"; do
  { cat "$base" | "$bin" process - --format json --lenient 2>&1; echo "exit $?"; } | sed "s#$bin#BIN#g" | md5sum
done | uniq | wc -l | grep -qx 1 || { echo "DIFFERS: process - from a pipe"; fail=1; }
cases=$((cases + 1))
echo "$cases cases compared, $([ $fail = 0 ] && echo 'all the same' || echo 'some differ')"
exit $fail
