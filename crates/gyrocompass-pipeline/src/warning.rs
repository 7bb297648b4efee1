//! Quality warnings of a cycle: typed here, written in the JSON (`cycles[].warnings[]`) and the
//! table as their text.

use std::fmt;

use gyrocompass_core::estimate::least_squares::BiasModel;
use gyrocompass_core::CoreError;

/// One quality warning of a cycle. Its [`Display`](fmt::Display) is the text of the JSON.
#[derive(Debug, Clone, PartialEq)]
pub enum CycleWarning {
    /// The least-squares solution with the `lsq` block's bias model failed.
    Lsq {
        /// The bias model of the `lsq` block.
        bias_model: BiasModel,
        /// Why it failed.
        error: CoreError,
    },
    /// The horizontal signal is not clearly above its uncertainty.
    WeakHorizontal,
    /// The paper's closed forms failed.
    Paper(CoreError),
    /// Samples of a dwell far from its median (the text of the dwell's outlier check).
    Outliers(String),
    /// The measured Earth rate fails the plausibility check (the text of
    /// [`plausibility::warning`](crate::plausibility::warning)).
    ImplausibleEarthRate(String),
    /// The cycle's tilt readings could not be used; it was solved as level.
    Tilt(crate::tilt::TiltError),
    /// A headline estimator beyond the built-in ones failed on this cycle.
    Estimator {
        /// The estimator's name.
        name: &'static str,
        /// Its message.
        message: String,
    },
    /// A warning of the second rate column of a two-column run (`--rate-column X,Y`).
    Channel {
        /// The column.
        column: String,
        /// Its warning.
        warning: Box<CycleWarning>,
    },
}

impl CycleWarning {
    /// This warning as one of the second rate column's.
    pub fn for_channel(self, column: &str) -> Self {
        CycleWarning::Channel {
            column: column.to_string(),
            warning: Box::new(self),
        }
    }
}

impl fmt::Display for CycleWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CycleWarning::ImplausibleEarthRate(text) | CycleWarning::Outliers(text) => {
                f.write_str(text)
            }
            CycleWarning::Lsq { bias_model, error } => {
                write!(f, "lsq ({}): {error}", bias_model.name())
            }
            CycleWarning::WeakHorizontal => f.write_str(
                "weak horizontal signal: the azimuth is not clearly above its uncertainty",
            ),
            CycleWarning::Paper(error) => write!(f, "paper: {error}"),
            CycleWarning::Tilt(error) => {
                write!(
                    f,
                    "tilt: {error}; the cycle is solved as if the table were level"
                )
            }
            CycleWarning::Estimator { name, message } => write!(f, "{name}: {message}"),
            CycleWarning::Channel { column, warning } => write!(f, "{column}: {warning}"),
        }
    }
}

impl serde::Serialize for CycleWarning {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warnings_read_and_serialise_as_their_text() {
        let lsq = CycleWarning::Lsq {
            bias_model: BiasModel::Linear,
            error: CoreError::NoSamples,
        };
        assert_eq!(
            lsq.to_string(),
            format!("lsq (linear): {}", CoreError::NoSamples)
        );
        assert_eq!(
            CycleWarning::WeakHorizontal.to_string(),
            "weak horizontal signal: the azimuth is not clearly above its uncertainty"
        );
        assert_eq!(
            CycleWarning::Estimator {
                name: "paper",
                message: crate::estimator::PAPER_LACKS_POSITIONS.into(),
            }
            .to_string(),
            "paper: the cycle lacks one of the positions at 0, 90, 180, 270 degrees"
        );
        let gls = CycleWarning::Estimator {
            name: "gls",
            message: "no noise model".into(),
        };
        assert_eq!(gls.to_string(), "gls: no noise model");
        assert_eq!(
            serde_json::to_string(&vec![CycleWarning::WeakHorizontal, gls]).unwrap(),
            "[\"weak horizontal signal: the azimuth is not clearly above its uncertainty\",\"gls: no noise model\"]"
        );
    }
}
