//! The phase (angle) record that every statistic works on, and how it is built from rate
//! samples without losing accuracy.
//!
//! A gyro's rate `y_i` (°/h) sampled every `tau0` seconds is integrated to the angle
//! `x_{i+1} = x_i + (y_i − ȳ)·tau0` (°/h·s), `x_0 = 0`. The mean `ȳ` is removed first, so a
//! 1000 °/h bias does not make `x` grow to 10⁶·N and eat the digits that the second differences
//! need: every Allan-family statistic is blind to a linear phase ramp (a constant rate), so nothing
//! else changes. Both the mean and the running integral use Neumaier's compensated summation.
//!
//! Memory: the record is one `Vec<f64>` of N + 1 values, built in place from the rate samples
//! (8 bytes per sample). Samples arrive through [`SampleBuffer`], which stores them in large
//! chunks and hands them over to one exact-size vector, freeing chunk after chunk, so that the peak
//! stays near 8 bytes per sample instead of the 16 of a doubling `Vec`.

use rayon::prelude::*;

use gyrocompass_core::units::{RateUnit, DEG_PER_RAD, S_PER_H};

use crate::error::AllanError;

/// Neumaier's compensated sum (Kahan–Babuška): the error does not grow with the count.
///
/// # References
/// A. Neumaier, "Rundungsfehleranalyse einiger Verfahren zur Summation endlicher Summen",
/// ZAMM 54 (1974) 39–51.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NeumaierSum {
    sum: f64,
    compensation: f64,
}

impl NeumaierSum {
    /// A sum of zero.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one term.
    ///
    /// The rounding error of `sum + value` comes from Knuth's branch-free TwoSum; it is exact,
    /// so it is the same number as Neumaier's `(big − t) + small` after comparing magnitudes,
    /// without the comparison (a data-dependent branch in the integration's inner loop).
    #[inline]
    pub fn add(&mut self, value: f64) {
        let t = self.sum + value;
        let value_part = t - self.sum;
        let sum_part = t - value_part;
        self.compensation += (self.sum - sum_part) + (value - value_part);
        self.sum = t;
    }

    /// Adds another compensated sum (both of its parts).
    #[inline]
    pub fn add_sum(&mut self, other: &NeumaierSum) {
        self.add(other.sum);
        self.add(other.compensation);
    }

    /// The compensated total.
    #[inline]
    pub fn total(&self) -> f64 {
        self.sum + self.compensation
    }
}

/// Samples per chunk of a [`SampleBuffer`]: 8 Mi values = 64 MiB, above glibc's largest dynamic
/// mmap threshold (32 MiB), so a freed chunk goes straight back to the operating system.
const CHUNK_LEN: usize = 8 << 20;

/// An append-only store of samples that grows without reallocating (see the module docs).
#[derive(Debug, Default)]
pub struct SampleBuffer {
    chunks: Vec<Vec<f64>>,
    len: usize,
}

impl SampleBuffer {
    /// An empty buffer.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends one sample.
    #[inline]
    pub fn push(&mut self, value: f64) {
        match self.chunks.last_mut() {
            Some(chunk) if chunk.len() < chunk.capacity() => chunk.push(value),
            _ => {
                let mut chunk = Vec::with_capacity(CHUNK_LEN);
                chunk.push(value);
                self.chunks.push(chunk);
            }
        }
        self.len += 1;
    }

    /// Number of samples stored.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no sample is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Moves the samples into one vector with room for `extra` more, freeing chunks as it goes.
    pub fn into_vec(self, extra: usize) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.len + extra);
        for chunk in self.chunks {
            out.extend_from_slice(&chunk);
            drop(chunk);
        }
        out
    }
}

/// What the input samples are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    /// Rate (fractional frequency for clocks): integrated to phase.
    Rate,
    /// Angle (phase): used as it is.
    Angle,
}

impl InputKind {
    /// The factor that turns values in `unit` into the analysis's units: °/h for rate, °/h·s
    /// for angle (degrees for `dph`/`dps`, radians for `radps`). `None` is raw: no conversion
    /// (a clock's fractional frequency, or values in their own units).
    pub fn factor(self, unit: Option<RateUnit>) -> f64 {
        match (self, unit) {
            (_, None) => 1.0,
            (InputKind::Rate, Some(RateUnit::Dph)) => 1.0,
            (InputKind::Rate, Some(RateUnit::Dps)) => S_PER_H,
            (InputKind::Rate, Some(RateUnit::Radps)) => DEG_PER_RAD * S_PER_H,
            (InputKind::Angle, Some(RateUnit::Dph | RateUnit::Dps)) => S_PER_H,
            (InputKind::Angle, Some(RateUnit::Radps)) => DEG_PER_RAD * S_PER_H,
        }
    }
}

/// A phase record `x_0 … x_{N}` sampled every `tau0_s` seconds.
///
/// `x` is in rate units × seconds (°/h·s for a gyro in °/h, seconds for a clock's fractional
/// frequency), so that deviations come out in the rate's units.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseRecord {
    x: Vec<f64>,
    tau0_s: f64,
    /// Phase indices where a stretch after a gap starts (see [`PhaseRecord::with_gaps`]).
    breaks: Vec<usize>,
}

impl PhaseRecord {
    /// Builds the record from rate samples (in place: `rates` becomes the phase vector).
    ///
    /// The mean rate is removed before integration (see the module docs).
    pub fn from_rate(mut rates: Vec<f64>, tau0_s: f64) -> Result<Self, AllanError> {
        check_tau0(tau0_s)?;
        if rates.len() < 2 {
            return Err(AllanError::TooFewSamples {
                got: rates.len(),
                need: 2,
            });
        }
        // One pass for the block sums (which also reveal a non-finite sample), one to integrate.
        let blocks = block_sums(&rates);
        if blocks.iter().any(|b| !b.total().is_finite()) {
            check_finite(&rates)?;
        }
        let mut total = NeumaierSum::new();
        blocks.iter().for_each(|b| total.add_sum(b));
        let mean = total.total() / rates.len() as f64;
        rates.push(0.0);
        integrate_in_place(&mut rates, &blocks, mean, tau0_s);
        Ok(Self {
            x: rates,
            tau0_s,
            breaks: Vec::new(),
        })
    }

    /// Builds the record from phase (angle) samples, used as they are.
    pub fn from_phase(x: Vec<f64>, tau0_s: f64) -> Result<Self, AllanError> {
        check_tau0(tau0_s)?;
        check_finite(&x)?;
        if x.len() < 3 {
            return Err(AllanError::TooFewSamples {
                got: x.len(),
                need: 3,
            });
        }
        Ok(Self {
            x,
            tau0_s,
            breaks: Vec::new(),
        })
    }

    /// Builds the record from samples of either kind.
    pub fn new(samples: Vec<f64>, kind: InputKind, tau0_s: f64) -> Result<Self, AllanError> {
        match kind {
            InputKind::Rate => Self::from_rate(samples, tau0_s),
            InputKind::Angle => Self::from_phase(samples, tau0_s),
        }
    }

    /// Marks gaps in a record built from rate: `before_sample` lists the (0-based, increasing)
    /// rate samples that follow a gap in time. The record is then a set of stretches, phase
    /// points `[0, j₁]`, `[j₁, j₂]`, …: across a gap the phase has an unknown offset, so every
    /// statistic pools the terms of the stretches and skips those that would straddle a gap.
    pub fn with_gaps(mut self, before_sample: Vec<usize>) -> Result<Self, AllanError> {
        let n = self.x.len();
        let ok = before_sample.windows(2).all(|w| w[0] < w[1])
            && before_sample.iter().all(|&j| j >= 1 && j + 1 < n);
        if !ok {
            return Err(AllanError::BadGaps {
                reason: format!(
                    "gap positions must increase and lie inside the record of {} samples",
                    n - 1
                ),
            });
        }
        self.breaks = before_sample;
        Ok(self)
    }

    /// The contiguous stretches, as ranges of phase indices (one for a record without gaps).
    pub fn segments(&self) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
        let starts = std::iter::once(0).chain(self.breaks.iter().copied());
        let ends = self
            .breaks
            .iter()
            .map(|&b| b + 1)
            .chain(std::iter::once(self.x.len()));
        starts.zip(ends).map(|(a, b)| a..b)
    }

    /// Number of stretches (gaps + 1).
    pub fn segment_count(&self) -> usize {
        self.breaks.len() + 1
    }

    /// The phase of the longest stretch (all of it without gaps).
    pub fn longest_segment(&self) -> &[f64] {
        let r = self
            .segments()
            .max_by_key(|r| r.len())
            .unwrap_or(0..self.x.len());
        &self.x[r]
    }

    /// The phase values.
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// Number of phase points (N + 1 for N rate samples).
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether the record is empty (never, for a constructed record).
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The sample interval, s.
    pub fn tau0_s(&self) -> f64 {
        self.tau0_s
    }
}

/// Samples per block of the parallel sums and of the parallel prefix sum.
const BLOCK: usize = 1 << 16;

/// The compensated sum of every block of `v` (blocks run in parallel).
fn block_sums(v: &[f64]) -> Vec<NeumaierSum> {
    v.par_chunks(BLOCK)
        .map(|c| {
            let mut s = NeumaierSum::new();
            c.iter().for_each(|&y| s.add(y));
            s
        })
        .collect()
}

/// Turns `v = [y_0 … y_(N−1), _]` into the exclusive prefix sums of `(y_i − mean)·tau0`,
/// `v[i] = Σ_(j<i) (y_j − mean)·tau0`, in place, every block from its offset in parallel.
///
/// A block's total of `y − mean` comes from its compensated sum of `y` (`blocks`, one per
/// [`BLOCK`] samples): `(S − p) + (c − e)` with `S + c` the sum and `p + e = L·mean` exactly (an
/// FMA split), so it is as accurate as summing `y − mean` again and costs no pass over the data.
fn integrate_in_place(v: &mut [f64], blocks: &[NeumaierSum], mean: f64, tau0_s: f64) {
    let n = v.len() - 1;
    let mut offsets = Vec::with_capacity(blocks.len());
    let mut acc = NeumaierSum::new();
    for (b, s) in blocks.iter().enumerate() {
        offsets.push(acc);
        let len = (BLOCK.min(n - b * BLOCK)) as f64;
        let p = len * mean;
        let e = len.mul_add(mean, -p);
        let mut t = NeumaierSum::new();
        t.add(s.sum - p);
        t.add(s.compensation - e);
        acc.add(t.sum * tau0_s);
        acc.add(t.compensation * tau0_s);
    }
    v[n] = acc.total();
    v[..n]
        .par_chunks_mut(BLOCK)
        .zip(offsets.into_par_iter())
        .for_each(|(c, mut acc)| {
            for slot in c.iter_mut() {
                let y = *slot;
                *slot = acc.total();
                acc.add((y - mean) * tau0_s);
            }
        });
}

fn check_tau0(tau0_s: f64) -> Result<(), AllanError> {
    if tau0_s.is_finite() && tau0_s > 0.0 {
        Ok(())
    } else {
        Err(AllanError::BadTau0 { tau0_s })
    }
}

fn check_finite(v: &[f64]) -> Result<(), AllanError> {
    match v.iter().position(|s| !s.is_finite()) {
        Some(index) => Err(AllanError::NonFinite { index }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Neumaier's sum of 1, 1e100, 1, −1e100 is exactly 2; a naive sum gives 0.
    #[test]
    fn neumaier_recovers_lost_digits() {
        let mut s = NeumaierSum::new();
        for v in [1.0, 1e100, 1.0, -1e100] {
            s.add(v);
        }
        assert_eq!(s.total(), 2.0);
    }

    /// TwoSum's error term is Neumaier's: the same bits on sums that cancel, grow and mix
    /// magnitudes.
    #[test]
    fn two_sum_is_neumaier() {
        let neumaier = |s: &mut (f64, f64), v: f64| {
            let t = s.0 + v;
            let (big, small) = if s.0.abs() >= v.abs() {
                (s.0, v)
            } else {
                (v, s.0)
            };
            s.1 += (big - t) + small;
            s.0 = t;
        };
        let mut a = NeumaierSum::new();
        let mut b = (0.0, 0.0);
        for i in 0..10_000u32 {
            let v = (f64::from(i) * 0.7).sin() * 10f64.powi((i % 41) as i32 - 20) + 1e3;
            a.add(v);
            neumaier(&mut b, v);
            a.add(-v * 0.999);
            neumaier(&mut b, -v * 0.999);
            assert_eq!(
                (a.sum.to_bits(), a.compensation.to_bits()),
                (b.0.to_bits(), b.1.to_bits())
            );
        }
    }

    #[test]
    fn rate_is_integrated_after_removing_the_mean() {
        let p = PhaseRecord::from_rate(vec![3.0, 5.0, 4.0], 2.0).unwrap();
        // mean 4: increments (-1, 1, 0)·2.
        assert_eq!(p.x(), &[0.0, -2.0, 0.0, 0.0]);
    }

    #[test]
    fn gaps_split_the_record_into_stretches() {
        let p = PhaseRecord::from_rate(vec![1.0; 10], 1.0).unwrap();
        let p = p.with_gaps(vec![3, 7]).unwrap();
        assert_eq!(p.segments().collect::<Vec<_>>(), vec![0..4, 3..8, 7..11]);
        assert_eq!(p.longest_segment().len(), 5);
        let q = PhaseRecord::from_rate(vec![1.0; 10], 1.0).unwrap();
        assert!(q.clone().with_gaps(vec![0]).is_err());
        assert!(q.with_gaps(vec![5, 5]).is_err());
    }

    #[test]
    fn sample_buffer_round_trips() {
        let mut b = SampleBuffer::new();
        for i in 0..1000 {
            b.push(i as f64);
        }
        let v = b.into_vec(1);
        assert_eq!(v.len(), 1000);
        assert!(v.capacity() >= 1001);
        assert_eq!(v[999], 999.0);
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        assert_eq!(
            PhaseRecord::from_rate(vec![1.0, f64::NAN], 1.0),
            Err(AllanError::NonFinite { index: 1 })
        );
        assert!(matches!(
            PhaseRecord::from_rate(vec![1.0, 2.0], 0.0),
            Err(AllanError::BadTau0 { .. })
        ));
        assert!(matches!(
            PhaseRecord::from_phase(vec![1.0], 1.0),
            Err(AllanError::TooFewSamples { got: 1, need: 3 })
        ));
    }
}
