#!/bin/bash
# The bytes of simulated campaigns and Monte Carlo results, as MD5 lines, for checking that a
# change to the simulator keeps them (BENCHMARKS.md, `simulate`):
#   scripts/sim_refcheck.sh BINARY bench-data/refrun > before.txt   (then diff two lists; use
#   the same scratch folder for both: the demo JSON names it)
B=$1; O=$2; rm -rf $O; mkdir -p $O
cat > $O/ryu.toml <<'T'
[output]
quantization_dph = 0.25
T
cat > $O/counts.toml <<'T'
[output]
counts_per_dph = 3.0
T
cat > $O/sine.toml <<'T'
[sensor]
ripple_shape = "sine"
rrw_dph_per_rt_h = 0.01
drift_dph_per_h = 0.001
T
i=0
run() { i=$((i+1)); $B simulate "$@" -o $O/s$i > /dev/null 2>&1 || echo "fail $*"; (cd $O/s$i && md5sum * | sed "s|^|s$i $* |"); rm -rf $O/s$i; }
for p in cvg43-paper ideal tactical-cvg mems fog-nav; do
  run --preset $p --seed 3
  run --preset $p --seed 4 --rate-hz 100 --cycles 2 --power-ons 1 --table-angles
  run --preset $p --seed 5 --rate-hz 7 --cycles 2 --single-file --no-labels
done
run --preset cvg43-paper --rate-hz 1000 --cycles 1 --power-ons 1 --seed 9 --table-angles
run --preset cvg43-paper --rate-hz 3 --model $O/ryu.toml --cycles 2 --seed 2
run --preset cvg43-paper --rate-hz 10 --model $O/counts.toml --cycles 2 --seed 2 --table-angles
run --preset cvg43-paper --rate-hz 50 --model $O/sine.toml --cycles 2 --seed 2 --no-temperature
for p in cvg43-paper tactical-cvg mems; do
  $B montecarlo --preset $p --runs 300 --seed 7 --format json 2>/dev/null | grep -v '"elapsed_s"\|"cycles_per_s"' | md5sum | sed "s|^|mc $p |"
done
$B montecarlo --preset cvg43-paper --runs 200 --seed 3 --reduction paper --format json 2>/dev/null | grep -v '"elapsed_s"\|"cycles_per_s"' | md5sum | sed "s|^|mc paper-red |"
$B montecarlo --preset cvg43-paper --runs 200 --seed 3 --model $O/sine.toml --format json 2>/dev/null | grep -v '"elapsed_s"\|"cycles_per_s"' | md5sum | sed "s|^|mc sine |"
$B demo --seed 2 --dir $O/demo --format json 2>/dev/null | grep -v elapsed | md5sum | sed "s|^|demo |"; (cd $O/demo && md5sum * | sed "s|^|demo-files |"); rm -rf $O/demo
