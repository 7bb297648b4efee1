//! Data helpers for time series: the moving average of the paper's pre-averaging and a min/max
//! decimation that keeps a long record's envelope at a plottable size.

/// The points whose time and value are both finite, in order.
pub fn finite(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    points
        .iter()
        .copied()
        .filter(|(t, v)| t.is_finite() && v.is_finite())
        .collect()
}

/// Median interval between consecutive times, s (`None` with fewer than two samples or no
/// positive interval).
pub fn median_interval_s(points: &[(f64, f64)]) -> Option<f64> {
    let mut dts: Vec<f64> = points
        .windows(2)
        .map(|w| w[1].0 - w[0].0)
        .filter(|dt| dt.is_finite() && *dt > 0.0)
        .collect();
    gyrocompass_core::stats::upper_median(&mut dts)
}

/// Moving average over full windows of `window_s` seconds (as many samples as the window holds
/// at the median interval), placed at the mean time of each window: the paper's pre-averaging
/// (1 s samples, 60 s windows). Empty when the series is shorter than one window.
pub fn moving_average(points: &[(f64, f64)], window_s: f64) -> Vec<(f64, f64)> {
    let Some(dt) = median_interval_s(points) else {
        return Vec::new();
    };
    if !(window_s.is_finite() && window_s > 0.0) {
        return Vec::new();
    }
    let n = gyrocompass_core::reduction::preaverage_window(window_s, dt);
    if points.len() < n {
        return Vec::new();
    }
    let (mut sum_t, mut sum_v) = (0.0, 0.0);
    let mut out = Vec::with_capacity(points.len() - n + 1);
    for (i, &(t, v)) in points.iter().enumerate() {
        sum_t += t;
        sum_v += v;
        if i >= n {
            sum_t -= points[i - n].0;
            sum_v -= points[i - n].1;
        }
        if i + 1 >= n {
            out.push((sum_t / n as f64, sum_v / n as f64));
        }
    }
    out
}

/// Decimates a series to at most `2 × bins` points: per bin of equal sample count, its minimum
/// and maximum in time order, so the drawn line keeps the envelope of every excursion. A series
/// that already fits is returned as it is.
pub fn envelope(points: &[(f64, f64)], bins: usize) -> Vec<(f64, f64)> {
    if bins == 0 || points.len() <= 2 * bins {
        return points.to_vec();
    }
    let per_bin = points.len().div_ceil(bins);
    let mut out = Vec::with_capacity(2 * bins);
    for chunk in points.chunks(per_bin) {
        let (mut lo, mut hi) = (chunk[0], chunk[0]);
        for &p in chunk {
            if p.1 < lo.1 {
                lo = p;
            }
            if p.1 > hi.1 {
                hi = p;
            }
        }
        if lo.0 <= hi.0 {
            out.extend([lo, hi]);
        } else {
            out.extend([hi, lo]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moving_average_of_a_ramp_is_the_ramp_at_window_centres() {
        let pts: Vec<(f64, f64)> = (0..120).map(|i| (i as f64, 2.0 * i as f64)).collect();
        let ma = moving_average(&pts, 60.0);
        // 120 samples, 60-sample windows: 61 full windows (the paper's 2-min dwell).
        assert_eq!(ma.len(), 61);
        for (t, v) in ma {
            assert!((v - 2.0 * t).abs() < 1e-9, "{t} {v}");
        }
    }

    #[test]
    fn moving_average_needs_one_full_window() {
        let pts: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, 1.0)).collect();
        assert!(moving_average(&pts, 60.0).is_empty());
        assert!(moving_average(&pts[..1], 1.0).is_empty());
    }

    #[test]
    fn envelope_keeps_extremes_and_order() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|i| (i as f64, if i == 5_003 { 100.0 } else { (i % 7) as f64 }))
            .collect();
        let env = envelope(&pts, 100);
        assert!(env.len() <= 200);
        assert!(env.iter().any(|p| p.1 == 100.0));
        assert!(env.windows(2).all(|w| w[0].0 <= w[1].0));
        assert_eq!(envelope(&pts[..50], 100).len(), 50);
    }
}
