//! The covariance of the dwell values of a schedule under a noise model.
//!
//! A dwell value is v_i = Σ_k w_ik x(t_ik) over its used samples (the reduction's weights, see
//! [`crate::schedule`]), so Cov(v_i, v_j) = Σ_k Σ_l w_ik w_jl R(t_ik, t_jl) with R the rate's
//! covariance function. Each term is summed exactly over the samples, in O(samples) per dwell:
//!
//! - white (ARW and rate quantization): per-sample variance σ_s² = (60 N)² f + q²/12 (f the rate
//!   in Hz: a sample is the mean over 1/f seconds), diagonal only, σ_s² Σ_k w_ik²;
//! - angle quantization Q: diagonal, 2 (3600 Q/T_i)²;
//! - Gauss–Markov σ² e^(−|Δt|/T): within a dwell by the recursion r_k = ρ (r_{k−1} + w_{k−1}),
//!   ρ = e^(−h/T), Σ w_k² + 2 Σ w_k r_k; across dwells i < j the kernel factors,
//!   σ² (Σ_k w_ik e^(−(t_i,last − t_ik)/T)) (Σ_l w_jl e^(−(t_jl − t_j,first)/T)) e^(−(t_j,first − t_i,last)/T);
//! - rate random walk K² min(t, t′)/3600 (t in s from the cycle start): across dwells i < j,
//!   K² t̄_i/3600 with t̄_i the weighted mean time; within a dwell
//!   Σ_k w_k t_k (w_k + 2 Σ_{l>k} w_l) K²/3600;
//! - drift with RMS rate D: D² (t̄_i − t_c)(t̄_j − t_c)/3600², t_c the mid-cycle time.

use nalgebra::DMatrix;

use crate::noise::NoiseModel;
use crate::schedule::Schedule;

/// The n×n covariance of the n dwell values of `schedule`, (°/h)².
pub fn dwell_covariance(noise: &NoiseModel, schedule: &Schedule) -> DMatrix<f64> {
    let d = &schedule.dwells;
    let n = d.len();
    let mut c = DMatrix::<f64>::zeros(n, n);
    for (i, dw) in d.iter().enumerate() {
        let f = 1.0 / dw.interval_s;
        let sample_var = (60.0 * noise.arw_deg_per_rt_h).powi(2) * f
            + noise.rate_quantization_dph.powi(2) / 12.0;
        let sum_w2: f64 = dw.weights.iter().map(|w| w * w).sum();
        let duration_s = dw.weights.len() as f64 * dw.interval_s;
        c[(i, i)] +=
            sample_var * sum_w2 + 2.0 * (3600.0 * noise.quantization_deg / duration_s).powi(2);
    }
    for term in noise.gauss_markov_terms() {
        let var = term.sigma_dph * term.sigma_dph;
        let parts: Vec<GmParts> = d.iter().map(|dw| GmParts::of(dw, term.tau_s)).collect();
        for i in 0..n {
            c[(i, i)] += var * parts[i].within;
            for j in i + 1..n {
                let gap = d[j].first_s - d[i].last_s();
                let v = var * parts[i].tail * parts[j].head * (-gap / term.tau_s).exp();
                c[(i, j)] += v;
                c[(j, i)] += v;
            }
        }
    }
    if noise.rrw_dph_per_rt_h > 0.0 {
        let k2 = noise.rrw_dph_per_rt_h.powi(2) / 3600.0;
        for i in 0..n {
            let dw = &d[i];
            let mut after = 0.0;
            let mut within = 0.0;
            for k in (0..dw.weights.len()).rev() {
                let w = dw.weights[k];
                within += w * dw.time_s(k) * (w + 2.0 * after);
                after += w;
            }
            c[(i, i)] += k2 * within;
            let t_i = dw.weighted_time_s();
            for j in i + 1..n {
                c[(i, j)] += k2 * t_i;
                c[(j, i)] += k2 * t_i;
            }
        }
    }
    if noise.drift_dph_per_h > 0.0 && n > 0 {
        let t_c = 0.5 * (d[0].first_s + d[n - 1].last_s());
        let dd = (noise.drift_dph_per_h / 3600.0).powi(2);
        for i in 0..n {
            for j in 0..n {
                c[(i, j)] += dd * (d[i].weighted_time_s() - t_c) * (d[j].weighted_time_s() - t_c);
            }
        }
    }
    c
}

/// The per-dwell sums of a Gauss–Markov kernel.
struct GmParts {
    /// Σ_k Σ_l w_k w_l ρ^|k−l|.
    within: f64,
    /// Σ_k w_k e^(−(t_last − t_k)/T).
    tail: f64,
    /// Σ_k w_k e^(−(t_k − t_first)/T).
    head: f64,
}

impl GmParts {
    fn of(dw: &crate::schedule::DwellTiming, tau_s: f64) -> Self {
        let rho = (-dw.interval_s / tau_s).exp();
        let w = &dw.weights;
        let (mut r, mut within, mut head, mut decay) = (0.0, 0.0, 0.0, 1.0);
        for (k, &wk) in w.iter().enumerate() {
            if k > 0 {
                r = rho * (r + w[k - 1]);
            }
            within += wk * wk + 2.0 * wk * r;
            head += wk * decay;
            decay *= rho;
        }
        let mut tail = 0.0;
        let mut decay = 1.0;
        for &wk in w.iter().rev() {
            tail += wk * decay;
            decay *= rho;
        }
        Self { within, tail, head }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise::GaussMarkovTerm;
    use crate::schedule::{DwellTiming, ScheduleOptions};
    use gyrocompass_core::geometry::Axis;
    use gyrocompass_pipeline::Cyclogram;

    /// Two short dwells, for brute-force double sums.
    fn two_dwells() -> Schedule {
        let dwell = |first_s: f64, weights: Vec<f64>| DwellTiming {
            position: 0,
            axis: Axis::horizontal_deg(0.0),
            first_s,
            interval_s: 0.5,
            weights,
        };
        Schedule {
            dwells: vec![
                dwell(1.25, vec![0.1, 0.2, 0.3, 0.4]),
                dwell(9.75, vec![0.25, 0.5, 0.25]),
            ],
            cycle_s: 11.0,
            measurement_s: 3.5,
        }
    }

    fn brute(s: &Schedule, kernel: impl Fn(f64, f64) -> f64) -> DMatrix<f64> {
        let n = s.dwells.len();
        DMatrix::from_fn(n, n, |i, j| {
            let (a, b) = (&s.dwells[i], &s.dwells[j]);
            let mut v = 0.0;
            for (k, wk) in a.weights.iter().enumerate() {
                for (l, wl) in b.weights.iter().enumerate() {
                    v += wk * wl * kernel(a.time_s(k), b.time_s(l));
                }
            }
            v
        })
    }

    /// Round-off of sums of a few dozen terms.
    const EXACT: f64 = 1e-12;

    #[test]
    fn gauss_markov_and_random_walk_match_double_sums() {
        let s = two_dwells();
        let noise = NoiseModel {
            gauss_markov: vec![GaussMarkovTerm {
                sigma_dph: 0.3,
                tau_s: 4.0,
            }],
            rrw_dph_per_rt_h: 0.7,
            ..NoiseModel::default()
        };
        let c = dwell_covariance(&noise, &s);
        let expected = brute(&s, |t, u| {
            0.09 * (-(t - u).abs() / 4.0).exp() + 0.49 * t.min(u) / 3600.0
        });
        assert!((c - expected).abs().max() < EXACT);
    }

    #[test]
    fn white_noise_of_a_mean_is_sixty_n_over_root_t() {
        let s = Schedule::new(&Cyclogram::paper(), &ScheduleOptions::default()).unwrap();
        let noise = NoiseModel {
            arw_deg_per_rt_h: 0.01,
            ..NoiseModel::default()
        };
        let c = dwell_covariance(&noise, &s);
        let sigma_d = 60.0 * 0.01 / 120f64.sqrt();
        assert!((c[(0, 0)].sqrt() / sigma_d - 1.0).abs() < EXACT);
        assert_eq!(c[(0, 1)], 0.0);
    }
}
