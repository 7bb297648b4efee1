"""Benchmark of BENCHMARKS.md: gyrocompass.allan against allantools.oadev (OADEV, octave taus).

    python python/bench/allan_bench.py time N        # both, same process, same array
    python python/bench/allan_bench.py memory N LIB  # one library (gyrocompass|allantools)
    python python/bench/allan_bench.py all N...      # both measurements for each N

The array is white noise from a seeded generator, float64, 100 Hz. Time is the wall clock of one
call. Peak memory is the process's peak resident set (ru_maxrss, which sees Rust and NumPy
allocations alike), measured in a fresh process per library, minus the resident set just after
the array was made: the memory the call adds.
"""

import json
import resource
import subprocess
import sys
import time

import numpy as np

RATE_HZ = 100.0


def make(n: int) -> np.ndarray:
    return np.random.default_rng(20261215).standard_normal(n)


def run(lib: str, y: np.ndarray):
    if lib == "gyrocompass":
        import gyrocompass

        r = gyrocompass.allan(y, rate_hz=RATE_HZ, kind="oadev", taus="octave")
        return r["tau_s"], r["deviation"]
    import allantools

    taus, devs, _, _ = allantools.oadev(y, rate=RATE_HZ, data_type="freq", taus="octave")
    return taus, devs


def peak_kib() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


#: Calls per library in the timing; the fastest is reported (the machine is shared), and all.
REPEATS = 3


def time_both(n: int) -> dict:
    import allantools  # noqa: F401  (imported before the clock starts)
    import gyrocompass  # noqa: F401

    y = make(n)
    out = {"n": n}
    results = {}
    for lib in ["gyrocompass", "allantools"]:
        times = []
        for _ in range(REPEATS):
            started = time.perf_counter()
            results[lib] = run(lib, y)
            times.append(time.perf_counter() - started)
        out[f"{lib}_s"] = min(times)
        out[f"{lib}_all_s"] = times
    (t1, d1), (t2, d2) = results["gyrocompass"], results["allantools"]
    common = np.intersect1d(t1, t2)
    a, b = d1[np.isin(t1, common)], d2[np.isin(t2, common)]
    out["common_taus"] = len(common)
    out["max_rel_diff"] = float(np.max(np.abs(a - b) / b))
    out["speedup"] = out["allantools_s"] / out["gyrocompass_s"]
    return out


def memory_one(n: int, lib: str) -> dict:
    # Import first, so that the baseline includes the module and NumPy.
    __import__(lib)
    y = make(n)
    base = peak_kib()
    started = time.perf_counter()
    run(lib, y)
    seconds = time.perf_counter() - started
    peak = peak_kib()
    return {"n": n, "lib": lib, "seconds": seconds, "array_mib": y.nbytes / 2**20,
            "baseline_mib": base / 1024, "peak_mib": peak / 1024, "added_mib": (peak - base) / 1024}


def main(argv):
    mode = argv[1]
    if mode == "time":
        print(json.dumps(time_both(int(float(argv[2])))))
    elif mode == "memory":
        print(json.dumps(memory_one(int(float(argv[2])), argv[3])))
    elif mode == "all":
        for n in argv[2:]:
            for args in (["time", n], ["memory", n, "gyrocompass"], ["memory", n, "allantools"]):
                r = subprocess.run([sys.executable, __file__, *args], capture_output=True, text=True)
                print(r.stdout.strip() or r.stderr.strip(), flush=True)
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main(sys.argv)
