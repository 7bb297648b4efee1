//! Estimators as values: the one list of estimator names ([`REGISTRY`]), and the
//! [`CycleEstimator`] trait by which a session gets the headline numbers of each cycle.
//!
//! Every place that names an estimator takes the name from the registry: the command line
//! (`process --estimator`, its possible values and their help, `montecarlo --estimators`), the
//! JSON (`estimator`, `headline.estimator`, `input.options.estimator`, `estimators[].name` of
//! `predict` and `montecarlo`) and the accuracy crate's estimators. Adding an estimator is one
//! [`Estimator`] variant and one registry entry (with the value that solves it).
//!
//! The paper's closed forms and least squares with each bias model are values here
//! ([`PaperClosedForm`], [`LeastSquares`]). Generalised least squares needs a noise model, which
//! lives in `gyrocompass-accuracy` (and that crate depends on this one), so its registry entry
//! has no value of its own ([`EstimatorInfo::needs_noise`]): the accuracy crate builds it from the
//! noise model (`gyrocompass_accuracy::process_gls::GlsEstimator`) and hands it to the session
//! ([`crate::session::Session::with_estimator`]).

use gyrocompass_core::estimate::least_squares::{self, BiasModel, LsqOptions};
use gyrocompass_core::units::rad_to_deg;

use crate::carousel::{BinOptions, CarouselGroup, CarouselHeadline};
use crate::cycle::{CycleReport, Headline, LsqReport, PaperRoles};
use crate::pipeline::ProcessOptions;

/// Which estimator: the paper's closed forms, least squares with a bias model, or GLS.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Estimator {
    /// The paper's closed forms (eqs. 2, 3, 12) on the first occurrence of each of U1…U6.
    Paper,
    /// Least squares with a bias model (unweighted, or weighted by `--dwell-sigma`).
    Lsq(BiasModel),
    /// Generalised least squares weighted by the dwell covariance of a noise model.
    Gls,
}

/// A registry entry: an estimator, its name and help, and the value that solves it.
#[derive(Clone, Copy)]
pub struct EstimatorInfo {
    /// The estimator.
    pub estimator: Estimator,
    /// Its name on the command line and in the JSON.
    pub name: &'static str,
    /// One line of help (the command line's possible values).
    pub help: &'static str,
    /// Whether it needs a noise model (`--noise FILE`) and so is built outside this crate; its
    /// [`EstimatorInfo::value`] then only says so in each cycle's warnings.
    pub needs_noise: bool,
    /// The value that gives the headline of a cycle.
    pub value: &'static dyn CycleEstimator,
}

impl std::fmt::Debug for EstimatorInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EstimatorInfo")
            .field("estimator", &self.estimator)
            .field("name", &self.name)
            .field("needs_noise", &self.needs_noise)
            .finish_non_exhaustive()
    }
}

/// Every estimator, in report order (the order of `predict`'s and `montecarlo`'s tables).
pub const REGISTRY: [EstimatorInfo; 6] = [
    EstimatorInfo {
        estimator: Estimator::Paper,
        name: "paper",
        help: "The paper's closed forms (eqs. 2, 3, 12)",
        needs_noise: false,
        value: &PaperClosedForm,
    },
    EstimatorInfo {
        estimator: Estimator::Lsq(BiasModel::Const),
        name: "lsq-const",
        help: "Least squares, one bias",
        needs_noise: false,
        value: &LeastSquares {
            bias_model: BiasModel::Const,
            name: "lsq-const",
        },
    },
    EstimatorInfo {
        estimator: Estimator::Lsq(BiasModel::ConstHv),
        name: "lsq-const-hv",
        help: "Least squares, horizontal and vertical bias",
        needs_noise: false,
        value: &LeastSquares {
            bias_model: BiasModel::ConstHv,
            name: "lsq-const-hv",
        },
    },
    EstimatorInfo {
        estimator: Estimator::Lsq(BiasModel::Linear),
        name: "lsq-linear",
        help: "Least squares with linear drift",
        needs_noise: false,
        value: &LeastSquares {
            bias_model: BiasModel::Linear,
            name: "lsq-linear",
        },
    },
    EstimatorInfo {
        estimator: Estimator::Lsq(BiasModel::Quadratic),
        name: "lsq-quadratic",
        help: "Least squares with quadratic drift",
        needs_noise: false,
        value: &LeastSquares {
            bias_model: BiasModel::Quadratic,
            name: "lsq-quadratic",
        },
    },
    EstimatorInfo {
        estimator: Estimator::Gls,
        name: "gls",
        help:
            "Generalised least squares weighted by the dwell covariance of a noise model (--noise)",
        needs_noise: true,
        value: &NeedsNoiseModel { name: "gls" },
    },
];

impl Estimator {
    /// Every estimator, in registry order.
    pub const ALL: [Estimator; REGISTRY.len()] = {
        let mut all = [Estimator::Paper; REGISTRY.len()];
        let mut i = 0;
        while i < REGISTRY.len() {
            all[i] = REGISTRY[i].estimator;
            i += 1;
        }
        all
    };

    /// Its registry entry.
    pub fn info(self) -> &'static EstimatorInfo {
        // The compiler checks that every estimator has an index; the tests that the index is
        // its entry.
        let i = match self {
            Estimator::Paper => 0,
            Estimator::Lsq(BiasModel::Const) => 1,
            Estimator::Lsq(BiasModel::ConstHv) => 2,
            Estimator::Lsq(BiasModel::Linear) => 3,
            Estimator::Lsq(BiasModel::Quadratic) => 4,
            Estimator::Gls => 5,
        };
        &REGISTRY[i]
    }

    /// The estimator's name (command line and JSON).
    pub fn name(self) -> &'static str {
        self.info().name
    }

    /// Parses an estimator name (exactly as in the registry).
    pub fn parse(name: &str) -> Option<Self> {
        REGISTRY
            .iter()
            .find(|e| e.name == name)
            .map(|e| e.estimator)
    }

    /// The value that gives the headline of a cycle.
    pub fn value(self) -> &'static dyn CycleEstimator {
        self.info().value
    }
}

/// The registry's names, in order.
pub fn names() -> impl Iterator<Item = &'static str> {
    REGISTRY.iter().map(|e| e.name)
}

/// A headline estimator of a session, solved per cycle from the cycle's reduced dwells.
pub trait CycleEstimator: Send + Sync {
    /// The name in the report (`estimator`, `headline.estimator`, `input.options.estimator`).
    fn name(&self) -> &'static str;

    /// The headline numbers of one estimated cycle (every other field of `cycle` is filled).
    ///
    /// # Errors
    /// A message for the cycle's warnings (prefixed with the name) when the cycle cannot be
    /// solved; the headline is then empty.
    fn headline(&self, cycle: &CycleReport, options: &ProcessOptions) -> Result<Headline, String>;

    /// The bins it solves a carousel group from ([`CycleEstimator::carousel_headline`]), when
    /// it solves carousels itself; if not (`None`, the default), a carousel group's headline is
    /// its least squares (docs/method.md §6.7) and no bins are cut.
    fn carousel_bins(&self) -> Option<BinOptions> {
        None
    }

    /// The headline of a carousel group from its bins and static dwells (called only when
    /// [`CycleEstimator::carousel_bins`] is given).
    ///
    /// # Errors
    /// A message for the group's warnings (prefixed with the name) when the group cannot be
    /// solved; the headline is then empty. The default refuses.
    fn carousel_headline(
        &self,
        _group: &CarouselGroup<'_>,
        _options: &ProcessOptions,
    ) -> Result<CarouselHeadline, String> {
        Err("does not solve a carousel".into())
    }
}

/// The paper's closed forms: the headline is the cycle's eq. 2, 3 and 12 numbers.
#[derive(Debug, Clone, Copy)]
pub struct PaperClosedForm;

/// Why [`PaperClosedForm`] gives no headline for a cycle (the cycle's warning says
/// `paper: ` and this).
pub const PAPER_LACKS_POSITIONS: &str =
    "the cycle lacks one of the positions at 0, 90, 180, 270 degrees";

impl CycleEstimator for PaperClosedForm {
    fn name(&self) -> &'static str {
        Estimator::Paper.name()
    }

    fn headline(&self, c: &CycleReport, options: &ProcessOptions) -> Result<Headline, String> {
        let roles = PaperRoles::of(&options.cyclogram);
        let has = |role: usize| {
            roles.positions[role].is_some_and(|p| c.dwells.iter().any(|d| d.position == p))
        };
        if !(0..4).all(has) {
            return Err(PAPER_LACKS_POSITIONS.into());
        }
        Ok(Headline {
            estimator: self.name(),
            azimuth_deg: c.azimuth_deg,
            azimuth_sigma_deg: c.azimuth_sigma_deg,
            latitude_deg: c.latitude_deg,
            latitude_corrected_deg: c.latitude_corrected_deg,
            latitude_sigma_deg: c.latitude_sigma_deg,
        })
    }
}

/// Least squares with a bias model: the cycle's `lsq` block when it has the same model, else a
/// solution of its own; the uncorrected latitude with κ = 1.
#[derive(Debug, Clone, Copy)]
pub struct LeastSquares {
    /// The bias model.
    pub bias_model: BiasModel,
    name: &'static str,
}

impl LeastSquares {
    /// Least squares with `bias_model`.
    pub fn new(bias_model: BiasModel) -> Self {
        Self {
            bias_model,
            name: Estimator::Lsq(bias_model).name(),
        }
    }
}

impl CycleEstimator for LeastSquares {
    fn name(&self) -> &'static str {
        self.name
    }

    fn headline(&self, c: &CycleReport, options: &ProcessOptions) -> Result<Headline, String> {
        let e = &options.estimate;
        // With a measured tilt, the cycle's dwells in the level frame (docs/method.md §7.1).
        let obs = match c
            .tilt
            .as_ref()
            .filter(|t| t.levelled.len() == c.dwells.len())
        {
            Some(t) => t.levelled.clone(),
            None => crate::cycle::observations(&c.dwells, &options.cyclogram, e.dwell_sigma_dph),
        };
        let solve = |k_ratio: f64| {
            least_squares::solve(
                &obs,
                &LsqOptions {
                    bias_model: self.bias_model,
                    k_ratio,
                },
            )
            .ok()
        };
        let kappa = e.k_ratio.unwrap_or(1.0);
        // The cycle's own block is this solution when the models agree (same inputs, same code).
        let corrected = if self.bias_model == e.bias_model {
            c.lsq.clone()
        } else {
            solve(kappa).as_ref().map(LsqReport::from_solution)
        };
        let uncorrected_latitude_deg = if e.k_ratio.is_none() {
            corrected.as_ref().and_then(|r| r.latitude_deg)
        } else {
            solve(1.0).and_then(|s| s.latitude_rad).map(rad_to_deg)
        };
        Ok(Headline {
            estimator: self.name,
            azimuth_deg: corrected.as_ref().map(|r| r.azimuth_deg),
            azimuth_sigma_deg: corrected.as_ref().and_then(|r| r.azimuth_sigma_deg),
            latitude_deg: uncorrected_latitude_deg,
            latitude_corrected_deg: e
                .k_ratio
                .and(corrected.as_ref().and_then(|r| r.latitude_deg)),
            latitude_sigma_deg: corrected.and_then(|r| r.latitude_sigma_deg),
        })
    }
}

/// The registry's value of an estimator built outside this crate from a noise model: used
/// when a session was not given the built value, it says so in every cycle's warnings.
#[derive(Debug, Clone, Copy)]
pub struct NeedsNoiseModel {
    name: &'static str,
}

impl CycleEstimator for NeedsNoiseModel {
    fn name(&self) -> &'static str {
        self.name
    }

    fn headline(&self, _: &CycleReport, _: &ProcessOptions) -> Result<Headline, String> {
        Err("needs a noise model (--noise FILE)".into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_registry_name_round_trips() {
        for (i, e) in REGISTRY.iter().enumerate() {
            assert_eq!(Estimator::parse(e.name), Some(e.estimator), "{}", e.name);
            assert_eq!(e.estimator.name(), e.name);
            assert!(std::ptr::eq(e.estimator.info(), &REGISTRY[i]), "{}", e.name);
            assert_eq!(e.value.name(), e.name);
            assert_eq!(Estimator::ALL[i], e.estimator);
            assert!(!e.help.is_empty());
        }
        let mut seen: Vec<&str> = names().collect();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), REGISTRY.len(), "names are unique");
    }

    #[test]
    fn unknown_and_near_names_are_refused() {
        for name in [
            "",
            "Paper",
            "lsq",
            "lsq-",
            "const-hv",
            "lsq-cubic",
            " gls",
            "gls ",
        ] {
            assert_eq!(Estimator::parse(name), None, "{name:?}");
        }
    }

    #[test]
    fn only_gls_needs_a_noise_model() {
        let needs: Vec<_> = REGISTRY.iter().filter(|e| e.needs_noise).collect();
        assert_eq!(needs.len(), 1);
        assert_eq!(needs[0].estimator, Estimator::Gls);
        assert_eq!(LeastSquares::new(BiasModel::Linear).name(), "lsq-linear");
    }
}
