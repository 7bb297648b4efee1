#!/usr/bin/env python3
"""Baseline for the simulator benchmark (BENCHMARKS.md): NumPy generation of a log
with the dominant terms of the cvg43-paper model (white rate noise, the 2 s square ripple, two
Gauss-Markov bias terms stepped at 1 s and interpolated, a constant Earth-rate projection per
dwell, 0.01 deg/h quantization) and pandas ``to_csv`` of the same columns as the simulator's default
layout (time_s, rate_dph, position, temperature_c).

It does less than the simulator (no moves, no ringing, no per-dwell geometry), so it is a
generous baseline. Usage: sim_baseline.py HOURS RATE_HZ OUT.csv
"""
import sys
import time

import numpy as np
import pandas as pd
from scipy.signal import lfilter


def main():
    hours, rate_hz, out = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
    n = int(round(hours * 3600 * rate_hz))
    rng = np.random.default_rng(1)
    t0 = time.perf_counter()
    t = (np.arange(n) + 0.5) / rate_hz
    white = 60.0 * 0.002 * np.sqrt(rate_hz) * rng.standard_normal(n)
    ripple = np.where((t % 2.0) < 1.0, 253.0, -253.0)
    knots = int(np.ceil(t[-1])) + 2
    bias = np.zeros(knots)
    for sigma, tau in ((0.5, 28800.0), (0.12, 1200.0)):
        a = np.exp(-1.0 / tau)
        e = sigma * np.sqrt(1 - a * a) * rng.standard_normal(knots)
        bias += lfilter([1.0], [1.0, -a], e)
    slow = np.interp(t, np.arange(knots, dtype=float), bias)
    dwell = (t // 128.0).astype(np.int64)
    earth = np.array([9.3, 3.2, -9.3, -3.2, 9.3, 11.6, -11.6, 9.3])[dwell % 8] * 1.021
    rate = np.round((-37.87 + earth + slow + white + ripple) * 100.0) / 100.0
    labels = np.array(["U1", "U2", "U3", "U4", "U1", "U5", "U6", "U1"])[dwell % 8]
    temp = np.round(21.0 + 1.5 * np.cos(2 * np.pi * t / 86400.0), 2)
    gen_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    pd.DataFrame({"time_s": t, "rate_dph": rate, "position": labels, "temperature_c": temp}).to_csv(
        out, index=False, float_format="%.4f"
    )
    write_s = time.perf_counter() - t1
    print(f"numpy generate: {n} rows in {gen_s:.3f} s = {n / gen_s:.3e} rows/s")
    print(f"pandas to_csv: {n} rows in {write_s:.3f} s = {n / write_s:.3e} rows/s")


if __name__ == "__main__":
    main()
