#!/usr/bin/env bash
# Runs the cargo-fuzz targets of fuzz/ one after the other, niced, each for SECONDS:
#   scripts/fuzz.sh SECONDS [TARGET...]      (all targets when none is named)
# Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`). Each target starts
# from its committed regression corpus (crates/gyrocompass/tests/bad_corpus/TARGET) plus a few
# real files, with a 2 GB RSS limit and a 10 s per-input timeout; the last line per target is
# libFuzzer's "Done N runs in S second(s)". A crash input lands in fuzz/artifacts/TARGET/: copy
# it into the regression corpus so that `cargo test` keeps it.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:?usage: scripts/fuzz.sh SECONDS [TARGET...]}
shift
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(log_reader pipeline cyclogram_toml calibration_toml noise_model imu_psins imu_csv allan_text allan_raw)
fi
seed() {
    local target=$1 dir=fuzz/corpus/$1
    mkdir -p "$dir"
    cp crates/gyrocompass/tests/bad_corpus/"$target"/* "$dir"/
    case $target in
        log_reader) cp crates/gyrocompass/tests/bad/*.csv "$dir"/; head -c 20000 examples/paper-campaign.csv >"$dir"/example-head.csv ;;
        pipeline) { printf '\0'; head -c 30000 examples/paper-campaign.csv; } >"$dir"/example-head.csv ;;
        cyclogram_toml) cp examples/*.toml "$dir"/ 2>/dev/null || true ;;
        imu_psins) head -c 20000 testdata/data/psins-lasergyro/lasergyro.imu >"$dir"/lasergyro-head.imu ;;
    esac
}
for target in "${targets[@]}"; do
    seed "$target"
    echo "== $target: ${seconds} s"
    (cd fuzz && nice -n 19 cargo +nightly fuzz run -O "$target" -- \
        -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -max_len=65536 \
        -print_final_stats=1 2>&1 | grep -E '^(Done|stat::number_of_executed_units|stat::peak_rss_mb|==[0-9]+== ERROR|SUMMARY)' || true)
done
