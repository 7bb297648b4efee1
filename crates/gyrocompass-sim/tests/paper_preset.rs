//! The `cvg43-paper` preset reproduces the paper's table (docs/method.md §5) in the places
//! docs/simulator.md names, for several seeds, processed with the paper's method by the real
//! pipeline.
//!
//! Every band below is "the same place as the paper" and says where its width comes from: the
//! paper's own scatter for the statistics of 12 cycles, the preset's turn-on repeatabilities for
//! bias and scale.

mod common;

use gyrocompass_io::process::process_paths;
use gyrocompass_pipeline::Cyclogram;
use gyrocompass_sim::{preset, writer::Layout};

/// Overall σ_A: the paper's 0.506°; with 24 cycles a sample σ has a ~15 % standard error and
/// the series offset dominates it, so 0.35°–0.70°.
const SIGMA_A_ALL_DEG: (f64, f64) = (0.35, 0.70);
/// Series means 0.795° apart in the paper; each mean has a standard error of ~0.3°/√12 ≈ 0.09°,
/// the difference ~0.13°: 0.5°–1.1° (≥ 2 standard errors each side).
const SERIES_OFFSET_DEG: (f64, f64) = (0.5, 1.1);
/// Within-series σ_A: the paper's 0.30°, 0.31°, with a ~20 % standard error at 12 cycles
/// (wider for the strongly correlated pairs of cycles): 0.15°–0.50°.
const SIGMA_A_SERIES_DEG: (f64, f64) = (0.15, 0.50);
/// U0_h of the first series: the paper's −38.15 °/h ± three times the preset's turn-on
/// repeatability (0.3 °/h) and the series mean's wander (0.5 °/h Gauss–Markov over ~3 runs of
/// independent values): ±1.5 °/h.
const BIAS_H_DPH: (f64, f64) = (-38.15 - 1.5, -38.15 + 1.5);
/// k_h and k_v: the paper's 1.021 and 1.280 ± 0.01 (three times the preset's 0.2 % turn-on
/// repeatability of the scale factor, 0.006 at k_v, plus the eq. 10 scatter over 12 cycles).
const SCALE_TOL: f64 = 0.01;
/// Eq. 3 latitude (no κ): atan(tan 50.429° · 1.280/1.021) = 56.6° for a perfect gyro; the
/// issue's "≈ 56–57°".
const LATITUDE_EQ3_DEG: (f64, f64) = (56.0, 57.0);
/// Eq. 12 latitude over all cycles: "within ~0.5° of 50.429°" (the paper: 0.340°).
const LATITUDE_EQ12_TOL_DEG: f64 = 0.5;
/// Raw 1 s spread of a dwell: the paper's 253.8 and 251.9 °/h; the preset's square ripple of
/// 253 °/h plus the Earth-rate and noise make it 240–265 °/h.
const RAW_SPREAD_DPH: (f64, f64) = (240.0, 265.0);
/// Spread after 1-min pre-averaging: the paper's 0.018 °/h; below 0.05 °/h.
const REDUCED_SPREAD_MAX_DPH: f64 = 0.05;

fn within(x: f64, (lo, hi): (f64, f64), what: &str, seed: u64) {
    assert!(
        (lo..=hi).contains(&x),
        "seed {seed}: {what} = {x} not in [{lo}, {hi}]"
    );
}

#[test]
fn cvg43_paper_campaign_lands_where_the_paper_does() {
    let c = Cyclogram::paper();
    let m = preset::cvg43_paper();
    for seed in [1, 2, 3] {
        let dir = tempfile::tempdir().unwrap();
        let w = common::simulate(dir.path(), &m, &c, seed, Layout::default());
        let first = common::process(&w, &c, m.site.latitude_deg);
        assert_eq!(first.series.len(), 2);
        let s1 = &first.series[0];
        let s2 = &first.series[1];
        within(
            first.summary.azimuth_std_deg.unwrap(),
            SIGMA_A_ALL_DEG,
            "σ_A all",
            seed,
        );
        let offset = s1.azimuth_mean_deg.unwrap() - s2.azimuth_mean_deg.unwrap();
        within(offset, SERIES_OFFSET_DEG, "A′ − A″", seed);
        within(
            s1.azimuth_std_deg.unwrap(),
            SIGMA_A_SERIES_DEG,
            "σ′_A",
            seed,
        );
        within(
            s2.azimuth_std_deg.unwrap(),
            SIGMA_A_SERIES_DEG,
            "σ″_A",
            seed,
        );
        within(s1.bias_h_mean_dph.unwrap(), BIAS_H_DPH, "U0_h", seed);
        within(
            s1.scale_h_mean.unwrap(),
            (1.021 - SCALE_TOL, 1.021 + SCALE_TOL),
            "k_h",
            seed,
        );
        within(
            s1.scale_v_mean.unwrap(),
            (1.280 - SCALE_TOL, 1.280 + SCALE_TOL),
            "k_v",
            seed,
        );
        within(
            s1.latitude_mean_deg.unwrap(),
            LATITUDE_EQ3_DEG,
            "φ eq. 3",
            seed,
        );
        let d = &first.cycles[0].dwells[0];
        within(d.raw_std_dph.unwrap(), RAW_SPREAD_DPH, "raw spread", seed);
        assert!(
            d.reduced_std_dph.unwrap() < REDUCED_SPREAD_MAX_DPH,
            "seed {seed}: {:?}",
            d.reduced_std_dph
        );

        // Eq. 12 with κ from the first series (eq. 11), as the paper did.
        let mut options = common::options(
            &c,
            m.site.latitude_deg,
            gyrocompass_core::reduction::Reduction::Paper,
            gyrocompass_pipeline::pipeline::SegmentationChoice::Label,
        );
        options.estimate.k_ratio = s1.k_ratio;
        let second = process_paths(&w.logs, &options).unwrap();
        let phi = second.summary.latitude_corrected_mean_deg.unwrap();
        assert!(
            (phi - m.site.latitude_deg).abs() < LATITUDE_EQ12_TOL_DEG,
            "seed {seed}: φ eq. 12 = {phi}"
        );
    }
}
