//! Scans of the steps between consecutive sample times, over a run of samples at once.
//!
//! A run is tens of thousands of samples; a scan sample by sample is a chain of dependent
//! operations (one running minimum, one early exit per step). These take eight steps at a time in
//! independent lanes, which the compiler vectorizes, and give the same answers.

const LANES: usize = 8;

/// The times where each step starts and where it ends (`times[..n - 1]`, `times[1..]`; both empty
/// for fewer than two).
fn ends(times: &[f64]) -> (&[f64], &[f64]) {
    match times.split_first() {
        Some((_, later)) => (&times[..later.len()], later),
        None => (&[], &[]),
    }
}

/// The least step between consecutive `times` (increasing; at least two): the running minimum of
/// the steps, which is the same in any order for positive steps.
pub fn least_step_s(times: &[f64]) -> f64 {
    let (earlier, later) = ends(times);
    let mut lanes = [f64::INFINITY; LANES];
    let mut earlier_chunks = earlier.chunks_exact(LANES);
    let mut later_chunks = later.chunks_exact(LANES);
    for (a, b) in (&mut earlier_chunks).zip(&mut later_chunks) {
        for i in 0..LANES {
            lanes[i] = lanes[i].min(b[i] - a[i]);
        }
    }
    let tail = earlier_chunks
        .remainder()
        .iter()
        .zip(later_chunks.remainder());
    let least = tail.fold(f64::INFINITY, |m, (a, b)| m.min(b - a));
    lanes.into_iter().fold(least, f64::min)
}

/// How many of the steps between consecutive `times`, from the first, are each at most
/// `limit_s` (`times.windows(2).take_while(|w| w[1] - w[0] <= limit_s).count()`).
pub fn steps_within(times: &[f64], limit_s: f64) -> usize {
    let (earlier, later) = ends(times);
    let mut done = 0;
    for (a, b) in earlier.chunks_exact(LANES).zip(later.chunks_exact(LANES)) {
        // `step <= limit` as the scan tests it (a NaN limit stops it too).
        let within = (0..LANES).fold(true, |all, i| all & (b[i] - a[i] <= limit_s));
        if !within {
            break;
        }
        done += LANES;
    }
    done + earlier[done..]
        .iter()
        .zip(&later[done..])
        .take_while(|(a, b)| *b - *a <= limit_s)
        .count()
}

#[cfg(test)]
mod tests {
    use super::{least_step_s, steps_within};
    use proptest::prelude::*;

    proptest! {
        /// Both equal the sample-by-sample scans, on increasing times with any steps.
        #[test]
        fn lanes_give_the_scans(steps in proptest::collection::vec(1u32..1000, 1..100), limit in 0u32..1200) {
            let mut times = vec![1e5];
            for s in &steps {
                times.push(times[times.len() - 1] + f64::from(*s) * 1e-3);
            }
            let limit_s = f64::from(limit) * 1e-3;
            let running = times.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min);
            prop_assert_eq!(least_step_s(&times).to_bits(), running.to_bits());
            let scan = times.windows(2).take_while(|w| w[1] - w[0] <= limit_s).count();
            prop_assert_eq!(steps_within(&times, limit_s), scan);
            prop_assert_eq!(steps_within(&times, f64::INFINITY), times.len() - 1);
            prop_assert_eq!(steps_within(&times, f64::NAN), 0);
        }
    }

    #[test]
    fn short_inputs() {
        assert_eq!(steps_within(&[], 1.0), 0);
        assert_eq!(steps_within(&[3.0], 1.0), 0);
        assert_eq!(least_step_s(&[1.0, 3.0]), 2.0);
    }
}
