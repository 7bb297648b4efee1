//! Two gyros of one device on the same table (`process --rate-column X,Y`): the second axis
//! horizontal and 90° clockwise of the first ([`crate::cyclogram::Cyclogram::second_axis`]),
//! each column processed alone, and each cycle's azimuth the weighted mean of the two.
//!
//! The two gyros have their own biases and scale factors, so a joint fit with one Earth-rate
//! vector would be wrong; solved apart, each gives the azimuth of the same table direction
//! (U1), and with independent noise the best combination is the circular mean weighted by
//! 1/σ², of σ = (1/σ₁² + 1/σ₂²)^(−1/2). The latitude is the first axis's: at a vertical
//! position the second axis is level, so it sees no vertical Earth rate.

use gyrocompass_core::units::{deg_to_rad, rad_to_deg};

use crate::campaign::series_and_summary;
use crate::cycle::Headline;
use crate::pipeline::ProcessReport;

/// One gyro's headline in a cycle of a two-column run (`cycles[].channels[]` in the JSON).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChannelHeadline {
    /// The rate column.
    pub rate_column: String,
    /// Its headline estimator's numbers.
    pub headline: Headline,
}

/// The two columns' cycles do not match (they come from the same rows, so this means the
/// second column has bad rows where the first has none, in lenient mode).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the rate columns {first} and {second} give different cycles ({reason}): process them one at a time to see why")]
pub struct ChannelMismatch {
    /// The first column.
    pub first: String,
    /// The second column.
    pub second: String,
    /// What differs.
    pub reason: String,
}

/// The weighted circular mean of two azimuths (degrees) and its σ; without both σ, the plain
/// circular mean and no σ.
fn combine_azimuth(a: (f64, Option<f64>), b: (f64, Option<f64>)) -> (f64, Option<f64>) {
    let (wa, wb, sigma) = match (a.1, b.1) {
        (Some(sa), Some(sb)) if sa > 0.0 && sb > 0.0 => {
            let (wa, wb) = (1.0 / (sa * sa), 1.0 / (sb * sb));
            (wa, wb, Some((wa + wb).sqrt().recip()))
        }
        _ => (1.0, 1.0, None),
    };
    let (ra, rb) = (deg_to_rad(a.0), deg_to_rad(b.0));
    let s = wa * ra.sin() + wb * rb.sin();
    let c = wa * ra.cos() + wb * rb.cos();
    (rad_to_deg(s.atan2(c)).rem_euclid(360.0), sigma)
}

/// Combines the reports of the two columns: `first`'s report with each cycle's headline
/// azimuth the weighted mean of both, `channels[]` holding each column's headline, and the
/// campaign statistics over the combined headlines. The second's warnings are kept, prefixed
/// with its column.
///
/// # Errors
/// [`ChannelMismatch`] when the two reports do not have the same cycles.
pub fn combine(
    mut first: ProcessReport,
    second: ProcessReport,
    columns: [&str; 2],
) -> Result<ProcessReport, ChannelMismatch> {
    let mismatch = |reason: String| ChannelMismatch {
        first: columns[0].to_string(),
        second: columns[1].to_string(),
        reason,
    };
    if first.cycles.len() != second.cycles.len() {
        return Err(mismatch(format!(
            "{} cycles against {}",
            first.cycles.len(),
            second.cycles.len()
        )));
    }
    for (c, d) in first.cycles.iter_mut().zip(&second.cycles) {
        if (c.series, c.index) != (d.series, d.index) || c.start_s != d.start_s {
            return Err(mismatch(format!(
                "series {} cycle {} at {} s against series {} cycle {} at {} s",
                c.series, c.index, c.start_s, d.series, d.index, d.start_s
            )));
        }
        let channels = vec![
            ChannelHeadline {
                rate_column: columns[0].to_string(),
                headline: c.headline.clone(),
            },
            ChannelHeadline {
                rate_column: columns[1].to_string(),
                headline: d.headline.clone(),
            },
        ];
        let (az, sigma) = match (c.headline.azimuth_deg, d.headline.azimuth_deg) {
            (Some(a), Some(b)) => {
                let (az, s) = combine_azimuth(
                    (a, c.headline.azimuth_sigma_deg),
                    (b, d.headline.azimuth_sigma_deg),
                );
                (Some(az), s)
            }
            (Some(a), None) => (Some(a), c.headline.azimuth_sigma_deg),
            (None, Some(b)) => (Some(b), d.headline.azimuth_sigma_deg),
            (None, None) => (None, None),
        };
        c.headline.azimuth_deg = az;
        c.headline.azimuth_sigma_deg = sigma;
        c.channels = Some(channels);
        c.warnings.extend(
            d.warnings
                .iter()
                .cloned()
                .map(|w| w.for_channel(columns[1])),
        );
    }
    let (series, summary) = series_and_summary(
        &first.cycles,
        first.estimator,
        first.input.options.latitude_deg,
    );
    for (old, mut st) in first.series.iter_mut().zip(series) {
        st.source = old.source.take();
        *old = st;
    }
    first.summary = summary;
    first.warnings.extend(
        second
            .warnings
            .into_iter()
            .map(|w| format!("{}: {w}", columns[1])),
    );
    first.channels = Some(columns.iter().map(|c| c.to_string()).collect());
    Ok(first)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn azimuths_combine_by_their_weights_across_north() {
        // Equal σ: the mean of 359° and 1° is 0°, σ/√2.
        let (a, s) = combine_azimuth((359.0, Some(0.2)), (1.0, Some(0.2)));
        assert!(a.min(360.0 - a) < 1e-9, "{a}");
        assert!((s.unwrap() - 0.2 / 2f64.sqrt()).abs() < 1e-12);
        // σ 0.1 against 0.3: weights 100 and 11.1, so 10° and 20° give ≈ 11.0°.
        let (a, s) = combine_azimuth((10.0, Some(0.1)), (20.0, Some(0.3)));
        let w = (100.0_f64, 1.0 / 0.09);
        let expect = rad_to_deg(
            (w.0 * 10f64.to_radians().sin() + w.1 * 20f64.to_radians().sin())
                .atan2(w.0 * 10f64.to_radians().cos() + w.1 * 20f64.to_radians().cos()),
        );
        assert!((a - expect).abs() < 1e-9 && (a - 11.0).abs() < 0.05, "{a}");
        assert!((s.unwrap() - (w.0 + w.1).sqrt().recip()).abs() < 1e-12);
        // Without σ: the plain mean, no σ.
        assert_eq!(combine_azimuth((10.0, None), (20.0, Some(0.1))).1, None);
    }
}
