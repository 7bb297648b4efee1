//! Segmentation by the `position` column: a dwell is a maximal run of rows with the same
//! non-empty label; rows with an empty label (the table moves or settles) belong to none. A time
//! gap longer than a move also ends a dwell: logs that stop recording between cycles go from the
//! last U1″ straight to the next cycle's U1 with no unlabelled row in between. (A shorter gap stays
//! inside the dwell, where the dwell checks report it as missing data.)

use super::{FoundDwell, RawDwell, SegmentationMode, Segmenter};
use crate::error::InputError;
use crate::source::{Sample, SampleRun};

/// The label segmenter.
#[derive(Debug)]
pub struct LabelSegmenter {
    current: Option<RawDwell>,
    outside: u64,
    split_gap_s: f64,
    /// Length of the last dwell: room reserved for the next (dwells of a cyclogram are alike).
    capacity: usize,
    /// A reduced dwell given back ([`Segmenter::recycle`]): its buffers hold the next one.
    spare: Option<RawDwell>,
}

impl LabelSegmenter {
    /// A new segmenter; a time gap longer than `split_gap_s` between two rows of the same label
    /// starts a new dwell.
    pub fn new(split_gap_s: f64) -> Self {
        Self {
            current: None,
            outside: 0,
            split_gap_s,
            capacity: 0,
            spare: None,
        }
    }

    fn close(&mut self, out: &mut Vec<FoundDwell>) {
        if let Some(dwell) = self.current.take() {
            self.capacity = dwell.len();
            out.push(FoundDwell {
                dwell,
                mode: SegmentationMode::Label,
                evidence: None,
            });
        }
    }
}

impl Segmenter for LabelSegmenter {
    fn push(&mut self, sample: &Sample, out: &mut Vec<FoundDwell>) -> Result<(), InputError> {
        match sample.position {
            None => {
                self.outside += 1;
                self.close(out);
            }
            Some(p) => {
                let split = self.current.as_ref().is_some_and(|d| {
                    d.position != p
                        || d.times_s
                            .last()
                            .is_some_and(|t| sample.time_s - t > self.split_gap_s)
                });
                if split {
                    self.close(out);
                }
                if self.current.is_none() {
                    self.current = Some(match self.spare.take() {
                        Some(spare) => spare.reused(p, self.capacity),
                        None => RawDwell::with_capacity(p, self.capacity),
                    });
                }
                if let Some(dwell) = self.current.as_mut() {
                    dwell.push(sample);
                }
            }
        }
        Ok(())
    }

    fn extend(&mut self, run: &SampleRun, from: usize, to: usize) -> usize {
        match self.current.as_mut() {
            // Rows of an empty label: each counted outside and ending no dwell (none is open).
            None if run.head.position.is_none() => {
                self.outside += (to - from) as u64;
                to - from
            }
            None => 0,
            Some(dwell) => {
                // Same label: up to the first gap that splits.
                let taken =
                    crate::steps::steps_within(&run.times_s[from - 1..to], self.split_gap_s);
                dwell.extend(run, from, from + taken);
                taken
            }
        }
    }

    fn recycle(&mut self, dwell: RawDwell) {
        self.spare = Some(dwell);
    }

    fn finish(&mut self, out: &mut Vec<FoundDwell>) -> Result<(), InputError> {
        self.close(out);
        Ok(())
    }

    fn rows_outside_dwells(&self) -> u64 {
        self.outside
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64, p: Option<usize>) -> Sample {
        Sample {
            line: t as u64 + 2,
            time_s: t,
            rate_dph: 1.0,
            position: p,
            table_azimuth_deg: None,
            table_elevation_deg: None,
            run: None,
            temperature_c: Some(20.0),
            tilt: None,
        }
    }

    #[test]
    fn runs_of_labels_become_dwells() {
        let mut seg = LabelSegmenter::new(30.0);
        let mut out = Vec::new();
        let labels = [Some(0), Some(0), None, Some(1), Some(1), Some(0), None];
        for (i, p) in labels.into_iter().enumerate() {
            seg.push(&sample(i as f64, p), &mut out).unwrap();
        }
        seg.finish(&mut out).unwrap();
        let got: Vec<_> = out
            .iter()
            .map(|d| (d.dwell.position, d.dwell.len()))
            .collect();
        assert_eq!(got, [(0, 2), (1, 2), (0, 1)]);
        assert_eq!(seg.rows_outside_dwells(), 2);
        assert_eq!(out[0].dwell.temperature_count, 2);
    }

    #[test]
    fn a_recycled_dwell_holds_the_next_as_a_fresh_one_would() {
        let labels = [
            Some(0),
            Some(0),
            Some(0),
            None,
            Some(1),
            Some(1),
            None,
            Some(0),
        ];
        let run = |recycle: bool| {
            let mut seg = LabelSegmenter::new(30.0);
            let mut got = Vec::new();
            for (i, p) in labels.into_iter().enumerate() {
                let mut s = sample(i as f64, p);
                s.temperature_c = Some(i as f64);
                s.run = Some(i / 4);
                let mut out = Vec::new();
                seg.push(&s, &mut out).unwrap();
                for f in out {
                    if recycle {
                        seg.recycle(f.dwell.clone());
                    }
                    got.push(f.dwell);
                }
            }
            let mut out = Vec::new();
            seg.finish(&mut out).unwrap();
            got.extend(out.into_iter().map(|f| f.dwell));
            got
        };
        let fresh = run(false);
        assert_eq!(fresh.len(), 3);
        assert_eq!(fresh[1].temperature_sum_c, 9.0);
        assert_eq!(fresh[1].run, Some(1));
        assert_eq!(run(true), fresh);
    }

    #[test]
    fn a_long_gap_splits_a_label_run() {
        let mut seg = LabelSegmenter::new(30.0);
        let mut out = Vec::new();
        for t in [0.0, 1.0, 2.0, 3.0, 40.0, 41.0, 50.0] {
            seg.push(&sample(t, Some(0)), &mut out).unwrap();
        }
        seg.finish(&mut out).unwrap();
        let got: Vec<_> = out.iter().map(|d| d.dwell.len()).collect();
        assert_eq!(got, [4, 3], "the 37 s gap splits, the 9 s one does not");
    }
}
