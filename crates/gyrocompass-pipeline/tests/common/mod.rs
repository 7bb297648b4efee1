//! The simulator's rows as unlabelled samples, with the labels kept aside as the truth: what
//! the segmenter tests compare a segmenter's dwells with.

// Each test binary compiles this module and uses a part of it.
#![allow(dead_code)]

use gyrocompass_pipeline::source::Sample;
use gyrocompass_sim::engine::{Row, Sink};
use gyrocompass_sim::SimError;

/// A labelled stretch of the simulated log.
#[derive(Debug, Clone, PartialEq)]
pub struct TrueDwell {
    pub label: String,
    pub start_s: f64,
    pub end_s: f64,
}

/// Which of the simulator's columns the samples keep besides time, rate and temperature.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub enum Keep {
    /// The power-on as the run (what the inferred segmenter sees).
    #[default]
    Run,
    /// The indexer's azimuth and elevation (the table segmenter).
    TableAngles,
    /// The indexer's azimuth only.
    TableAzimuth,
}

/// Collects the rows as samples without labels, and the labels as the truth.
#[derive(Default)]
pub struct Collect {
    pub samples: Vec<Sample>,
    pub truth: Vec<TrueDwell>,
    pub interval_s: f64,
    pub keep: Keep,
    power_on: usize,
}

impl Collect {
    /// An empty collector keeping `keep`.
    pub fn keeping(keep: Keep) -> Self {
        Self {
            keep,
            ..Self::default()
        }
    }
}

impl Sink for Collect {
    fn begin_power_on(&mut self, power_on: u32) -> Result<(), SimError> {
        self.power_on = power_on as usize;
        Ok(())
    }

    fn row(&mut self, row: &Row<'_>) -> Result<(), SimError> {
        if let Some(prev) = self.samples.last() {
            self.interval_s = row.time_s - prev.time_s;
        }
        // A label seen again within one and a half intervals continues the same dwell.
        let gap = 1.5 * self.interval_s.max(1e-3);
        match (row.label, self.truth.last_mut()) {
            (Some(l), Some(last)) if last.label == l && row.time_s - last.end_s < gap => {
                last.end_s = row.time_s;
            }
            (Some(l), _) => self.truth.push(TrueDwell {
                label: l.to_string(),
                start_s: row.time_s,
                end_s: row.time_s,
            }),
            (None, _) => {}
        }
        let angles = self.keep != Keep::Run;
        self.samples.push(Sample {
            line: self.samples.len() as u64 + 2,
            time_s: row.time_s,
            rate_dph: row.rate_dph,
            position: None,
            table_azimuth_deg: angles.then_some(row.table_azimuth_deg),
            table_elevation_deg: (self.keep == Keep::TableAngles)
                .then_some(row.table_elevation_deg),
            run: (self.keep == Keep::Run).then_some(self.power_on),
            temperature_c: Some(row.temperature_c),
            tilt: None,
        });
        Ok(())
    }

    fn end_power_on(&mut self) -> Result<(), SimError> {
        Ok(())
    }
}
