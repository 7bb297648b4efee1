//! The cyclogram: the sequence of table positions of one measurement cycle.
//!
//! A cyclogram file is TOML (see `examples/paper.cyclogram.toml` and `docs/cyclogram.md`):
//!
//! ```toml
//! name = "paper"
//! dwell_s = 120                      # default dwell time of every step
//! move_s = { min = 5.0, max = 15.0 } # time a move takes (used by segmentation and simulation)
//! sequence = ["U1", "U2", "U3", "U4", "U1", "U5", "U6", "U1"]
//!
//! [positions]
//! U1 = { theta_deg = 0 }
//! U2 = { theta_deg = 90 }
//! U3 = { theta_deg = 180 }
//! U4 = { theta_deg = 270 }
//! U5 = { elevation_deg = 90 }
//! U6 = { elevation_deg = -90 }
//! ```
//!
//! A step of `sequence` is a label, or a table `{ label = "U1", dwell_s = 60 }` to give that step
//! its own dwell time. A label that appears again is a repeat (the paper's U1′, U1″).
//!
//! A cyclogram with `rotation = { rate_dps = 6.0, start_deg = 0.0, revolutions = 10 }` is a
//! carousel (continuous rotation, docs/cyclogram.md): a cycle is that many turns of the
//! horizontal axis at that rate, then the static steps of `sequence` (which may be empty, or hold
//! e.g. an up and a down position for the latitude).

use std::collections::BTreeMap;
use std::path::Path;

use gyrocompass_core::geometry::{Axis, AxisDeg};
use serde::{Deserialize, Serialize};

/// The paper's cyclogram as TOML (docs/method.md §2).
pub const PAPER_CYCLOGRAM_TOML: &str = include_str!("../../../examples/paper.cyclogram.toml");

/// A named table position.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PositionSpec {
    /// Table angle θ, degrees clockwise from U1.
    #[serde(default)]
    pub theta_deg: f64,
    /// Elevation, degrees (+90 = axis up, −90 = down).
    #[serde(default)]
    pub elevation_deg: f64,
}

impl PositionSpec {
    /// The axis of this position.
    pub fn axis(&self) -> Axis {
        Axis::from_deg(AxisDeg {
            theta_deg: self.theta_deg,
            elevation_deg: self.elevation_deg,
        })
    }
}

/// The range of time a move between positions takes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MoveTime {
    /// Shortest move, s.
    pub min: f64,
    /// Longest move, s.
    pub max: f64,
}

/// Continuous rotation of the table (carouseling): the axis turns about the vertical at a
/// constant rate instead of indexing between positions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rotation {
    /// Table rate, degrees per second; positive turns θ clockwise (increasing), like the indexer.
    pub rate_dps: f64,
    /// θ at the start of the rotation, degrees.
    #[serde(default)]
    pub start_deg: f64,
    /// Whole turns in one cycle (also the default group of `process --revolutions`).
    #[serde(default = "default_revolutions")]
    pub revolutions: u32,
    /// The `position` label of the rows logged while the table turns (`ROT`).
    #[serde(default = "default_rotation_label")]
    pub label: String,
}

fn default_revolutions() -> u32 {
    1
}

/// The `position` label of a carousel's turning rows unless the cyclogram names another.
pub const ROTATION_LABEL: &str = "ROT";

fn default_rotation_label() -> String {
    ROTATION_LABEL.to_string()
}

impl Rotation {
    /// Time of one revolution, s.
    pub fn period_s(&self) -> f64 {
        360.0 / self.rate_dps.abs()
    }

    /// Time of the whole rotation of one cycle, s.
    pub fn duration_s(&self) -> f64 {
        f64::from(self.revolutions) * self.period_s()
    }

    /// θ at `t_s` seconds after the rotation started, degrees (not wrapped).
    pub fn theta_deg_at(&self, t_s: f64) -> f64 {
        self.start_deg + self.rate_dps * t_s
    }
}

/// Slowest table rate of a carousel, °/s (one turn in 100 h).
pub const MIN_ROTATION_RATE_DPS: f64 = 1.0e-3;

/// Fastest table rate of a carousel, °/s (10 turns per second).
pub const MAX_ROTATION_RATE_DPS: f64 = 3600.0;

/// One step of the sequence as written in the file. A step table holds `label` and `dwell_s`
/// and nothing else: a misspelt key is refused, not ignored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged, try_from = "RawStep")]
pub enum StepSpec {
    /// Just a label: the default dwell time.
    Label(String),
    /// A label with its own dwell time.
    Detailed {
        /// The position's label.
        label: String,
        /// The dwell time of this step, s.
        dwell_s: Option<f64>,
    },
}

/// The most characters of a TOML error message: room for toml's list of expected keys, not for a
/// huge quoted value.
const TOML_MESSAGE_CHARS: usize = 480;

/// A TOML error in `file:line:column` form: the location (`origin:line:column`, 1-based, the
/// column in characters) and toml's one-line message with control characters escaped, so that
/// input text cannot reach the terminal raw.
pub fn toml_error(origin: &str, text: &str, e: &toml::de::Error) -> (String, String) {
    let location = match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            format!("{origin}:{line}:{column}")
        }
        None => origin.to_string(),
    };
    let message = e.message().trim().replace('\n', " ");
    (
        location,
        // Escaped first, then cut: an escape is up to six characters.
        crate::text::cut(&crate::text::escape_controls(&message), TOML_MESSAGE_CHARS),
    )
}

/// A step as TOML gives it, before its keys are checked.
#[derive(Deserialize)]
#[serde(untagged)]
enum RawStep {
    Label(String),
    Table(BTreeMap<String, toml::Value>),
}

impl TryFrom<RawStep> for StepSpec {
    type Error = String;

    fn try_from(raw: RawStep) -> Result<Self, String> {
        let mut table = match raw {
            RawStep::Label(label) => return Ok(StepSpec::Label(label)),
            RawStep::Table(table) => table,
        };
        let label = match table.remove("label") {
            Some(toml::Value::String(label)) => label,
            Some(_) => return Err("a step's `label` must be a string".into()),
            None => return Err("a step table needs a `label`".into()),
        };
        let dwell_s = match table.remove("dwell_s") {
            None => None,
            Some(toml::Value::Float(v)) => Some(v),
            Some(toml::Value::Integer(v)) => Some(v as f64),
            Some(_) => return Err("a step's `dwell_s` must be a number of seconds".into()),
        };
        if let Some(key) = table.keys().next() {
            return Err(format!(
                "unknown field `{}` in a sequence step, expected `label` or `dwell_s`",
                crate::text::excerpt_escaped(key)
            ));
        }
        Ok(StepSpec::Detailed { label, dwell_s })
    }
}

/// The cyclogram file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CyclogramFile {
    /// A name for reports.
    #[serde(default)]
    pub name: Option<String>,
    /// Default dwell time per step, s.
    pub dwell_s: f64,
    /// Move time range, s.
    #[serde(default = "default_move")]
    pub move_s: MoveTime,
    /// Continuous rotation before the static steps (a carousel); absent for an indexing table.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<Rotation>,
    /// The order of positions in one cycle (may be empty only with `rotation`).
    #[serde(default)]
    pub sequence: Vec<StepSpec>,
    /// The positions by label.
    #[serde(default)]
    pub positions: BTreeMap<String, PositionSpec>,
}

fn default_move() -> MoveTime {
    MoveTime {
        min: 5.0,
        max: 15.0,
    }
}

/// One step of a validated cyclogram.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The position's label.
    pub label: String,
    /// Index of the position in [`Cyclogram::labels`].
    pub position: usize,
    /// Dwell time, s.
    pub dwell_s: f64,
    /// Whether this step repeats a position seen earlier in the cycle.
    pub repeat: bool,
}

/// A validated cyclogram.
///
/// The fields are private so that every value went through [`Cyclogram::from_file`]'s checks;
/// read them through the accessors.
#[derive(Debug, Clone, PartialEq)]
pub struct Cyclogram {
    name: String,
    labels: Vec<String>,
    positions: Vec<PositionSpec>,
    steps: Vec<Step>,
    move_s: MoveTime,
    rotation: Option<Rotation>,
    /// A carousel's sensing axis from the encoder's θ, degrees (0; 90 for [`Cyclogram::second_axis`]).
    axis_offset_deg: f64,
}

/// Most steps in one cycle's sequence: a cyclogram is a plan for a table, not a data file, and
/// the prediction and GLS solve a dense system of one row per step (1000 steps take about 1.4 s
/// in `predict`; the cost grows with the cube).
pub const MAX_STEPS: usize = 1_000;

/// Longest dwell of one step, s (about 116 days).
pub const MAX_DWELL_S: f64 = 1.0e7;

/// Longest move of the table, s (one hour).
pub const MAX_MOVE_S: f64 = 3600.0;

/// An error in a cyclogram file.
#[derive(Debug, thiserror::Error)]
pub enum CyclogramError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The TOML does not parse or has the wrong shape.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A value is invalid.
    #[error("{path}: {field}: {reason}")]
    Invalid {
        /// The file.
        path: String,
        /// The field at fault.
        field: String,
        /// What is wrong.
        reason: String,
    },
}

impl Cyclogram {
    /// The paper's cyclogram: U1 U2 U3 U4 U1′ U5 U6 U1″, 120 s dwells, 5–15 s moves.
    pub fn paper() -> Self {
        Self::from_toml_str(PAPER_CYCLOGRAM_TOML, "<built-in paper cyclogram>")
            .expect("the built-in cyclogram is valid")
    }

    /// Reads and validates a cyclogram file.
    pub fn from_path(path: &Path) -> Result<Self, CyclogramError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| CyclogramError::Io {
            path: name.clone(),
            source,
        })?;
        Self::from_toml_str(&text, &name)
    }

    /// Parses and validates cyclogram TOML; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, CyclogramError> {
        let file: CyclogramFile = toml::from_str(text).map_err(|e| {
            let (path, message) = toml_error(origin, text, &e);
            CyclogramError::Parse { path, message }
        })?;
        Self::from_file(file, origin)
    }

    /// Validates a parsed file.
    pub fn from_file(file: CyclogramFile, origin: &str) -> Result<Self, CyclogramError> {
        let invalid = |field: String, reason: &str| CyclogramError::Invalid {
            path: origin.to_string(),
            field,
            reason: reason.to_string(),
        };
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let dwell_reason = format!("must be a positive number of seconds up to {MAX_DWELL_S:e}");
        if !(positive(file.dwell_s) && file.dwell_s <= MAX_DWELL_S) {
            return Err(invalid("dwell_s".into(), &dwell_reason));
        }
        if !(file.move_s.min.is_finite()
            && file.move_s.min >= 0.0
            && file.move_s.max.is_finite()
            && file.move_s.max >= file.move_s.min
            && file.move_s.max <= MAX_MOVE_S)
        {
            return Err(invalid(
                "move_s".into(),
                &format!("needs 0 <= min <= max <= {MAX_MOVE_S} seconds"),
            ));
        }
        if let Some(r) = &file.rotation {
            if !(r.rate_dps.is_finite()
                && r.rate_dps.abs() >= MIN_ROTATION_RATE_DPS
                && r.rate_dps.abs() <= MAX_ROTATION_RATE_DPS)
            {
                return Err(invalid(
                    "rotation.rate_dps".into(),
                    &format!(
                        "must be a rate of {MIN_ROTATION_RATE_DPS} to {MAX_ROTATION_RATE_DPS} \
                         degrees per second in magnitude (the sign gives the direction)"
                    ),
                ));
            }
            if r.label.trim().is_empty()
                || r.label.trim() != r.label
                || file.positions.contains_key(&r.label)
            {
                return Err(invalid(
                    "rotation.label".into(),
                    "must be non-empty, with no surrounding spaces, and not a position's label",
                ));
            }
            if !r.start_deg.is_finite() {
                return Err(invalid("rotation.start_deg".into(), "must be finite"));
            }
            if r.revolutions == 0 || r.duration_s() > MAX_DWELL_S {
                return Err(invalid(
                    "rotation.revolutions".into(),
                    &format!("must be at least 1, and the rotation at most {MAX_DWELL_S:e} s long"),
                ));
            }
        }
        if file.sequence.is_empty() && file.rotation.is_none() {
            return Err(invalid("sequence".into(), "is empty"));
        }
        if file.sequence.len() > MAX_STEPS {
            return Err(invalid(
                "sequence".into(),
                &format!(
                    "has {} steps, more than the limit of {MAX_STEPS}",
                    file.sequence.len()
                ),
            ));
        }
        for (label, p) in &file.positions {
            if label.trim().is_empty() || label.trim() != label {
                return Err(invalid(
                    format!("positions.{label:?}"),
                    "labels must be non-empty with no surrounding spaces",
                ));
            }
            if !(p.theta_deg.is_finite()
                && p.elevation_deg.is_finite()
                && p.elevation_deg.abs() <= 90.0)
            {
                return Err(invalid(
                    format!("positions.{label}"),
                    "theta_deg must be finite and elevation_deg within [-90, 90]",
                ));
            }
        }
        let mut labels: Vec<String> = Vec::new();
        // Label → index, so that validation stays linear in the number of steps.
        let mut index: BTreeMap<&str, usize> = BTreeMap::new();
        let mut positions = Vec::new();
        let mut steps = Vec::new();
        for (i, step) in file.sequence.iter().enumerate() {
            let (label, dwell) = match step {
                StepSpec::Label(l) => (l.clone(), None),
                StepSpec::Detailed { label, dwell_s } => (label.clone(), *dwell_s),
            };
            let dwell_s = dwell.unwrap_or(file.dwell_s);
            if !(positive(dwell_s) && dwell_s <= MAX_DWELL_S) {
                return Err(invalid(format!("sequence[{i}].dwell_s"), &dwell_reason));
            }
            let Some((key, spec)) = file.positions.get_key_value(&label) else {
                return Err(invalid(
                    format!("sequence[{i}]"),
                    &format!("label {label:?} is not defined under [positions]"),
                ));
            };
            let (position, repeat) = match index.get(key.as_str()) {
                Some(&p) => (p, true),
                None => {
                    labels.push(label.clone());
                    positions.push(spec.clone());
                    index.insert(key.as_str(), labels.len() - 1);
                    (labels.len() - 1, false)
                }
            };
            steps.push(Step {
                label,
                position,
                dwell_s,
                repeat,
            });
        }
        Ok(Self {
            name: file.name.unwrap_or_else(|| "custom".to_string()),
            labels,
            positions,
            steps,
            move_s: file.move_s,
            rotation: file.rotation,
            axis_offset_deg: 0.0,
        })
    }

    /// The cyclogram as TOML in the file format (round-trips through [`Cyclogram::from_toml_str`]).
    pub fn to_toml(&self) -> String {
        let default_dwell = self.steps.first().map_or(120.0, |s| s.dwell_s);
        let file = CyclogramFile {
            name: Some(self.name.clone()),
            dwell_s: default_dwell,
            move_s: self.move_s,
            sequence: self
                .steps
                .iter()
                .map(|s| {
                    if s.dwell_s == default_dwell {
                        StepSpec::Label(s.label.clone())
                    } else {
                        StepSpec::Detailed {
                            label: s.label.clone(),
                            dwell_s: Some(s.dwell_s),
                        }
                    }
                })
                .collect(),
            positions: self
                .labels
                .iter()
                .cloned()
                .zip(self.positions.iter().cloned())
                .collect(),
            rotation: self.rotation.clone(),
        };
        toml::to_string(&file).expect("a cyclogram serialises to TOML")
    }

    /// A name for reports.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The distinct labels, in order of first appearance in the sequence.
    pub fn labels(&self) -> &[String] {
        &self.labels
    }

    /// The positions, indexed like [`Cyclogram::labels`].
    pub fn positions(&self) -> &[PositionSpec] {
        &self.positions
    }

    /// The steps of one cycle.
    pub fn steps(&self) -> &[Step] {
        &self.steps
    }

    /// Move time range, s.
    pub fn move_s(&self) -> MoveTime {
        self.move_s
    }

    /// The continuous rotation of a carousel cyclogram (`None`: an indexing table).
    pub fn rotation(&self) -> Option<&Rotation> {
        self.rotation.as_ref()
    }

    /// Whether this is a carousel cyclogram (it declares a `rotation`).
    pub fn is_carousel(&self) -> bool {
        self.rotation.is_some()
    }

    /// Refuses a carousel cyclogram where only an indexing table is handled, naming `what`.
    ///
    /// # Errors
    /// [`CyclogramError::Invalid`] on the `rotation` field when the cyclogram declares one.
    pub fn require_indexing(&self, what: &str) -> Result<(), CyclogramError> {
        match self.rotation {
            None => Ok(()),
            Some(_) => Err(CyclogramError::Invalid {
                path: self.name.clone(),
                field: "rotation".into(),
                reason: format!("{what} handles an indexing table only, not continuous rotation"),
            }),
        }
    }

    /// The labels a log's `position` field may hold: the positions' labels
    /// ([`Cyclogram::labels`]), then for a carousel the rotation's label, whose index is
    /// therefore `labels().len()` (see [`Cyclogram::rotation_index`]).
    pub fn log_labels(&self) -> Vec<String> {
        let mut labels = self.labels.clone();
        if let Some(r) = &self.rotation {
            labels.push(r.label.clone());
        }
        labels
    }

    /// The index of a carousel's rotation label among [`Cyclogram::log_labels`] (`None`: an
    /// indexing table).
    pub fn rotation_index(&self) -> Option<usize> {
        self.rotation.as_ref().map(|_| self.labels.len())
    }

    /// The same carousel grouped by `revolutions` whole turns (`process --revolutions N`)
    /// instead of the file's `rotation.revolutions`.
    ///
    /// # Errors
    /// [`CyclogramError::Invalid`] on `rotation` for an indexing cyclogram, and on
    /// `--revolutions` for 0.
    pub fn with_revolutions(&self, revolutions: u32) -> Result<Self, CyclogramError> {
        let invalid = |field: &str, reason: &str| CyclogramError::Invalid {
            path: self.name.clone(),
            field: field.into(),
            reason: reason.into(),
        };
        let Some(rotation) = &self.rotation else {
            return Err(invalid(
                "rotation",
                "--revolutions groups the turns of a carousel, and this cyclogram declares no rotation",
            ));
        };
        if revolutions == 0 {
            return Err(invalid("--revolutions", "must be at least 1"));
        }
        let mut out = self.clone();
        out.rotation = Some(Rotation {
            revolutions,
            ..rotation.clone()
        });
        Ok(out)
    }

    /// The cyclogram as a second gyro sees it: a horizontal axis 90° clockwise of this one's
    /// horizontal direction, on the same mount (`process --rate-column X,Y`, docs/log-format.md).
    /// Every position becomes horizontal at θ + 90° (the tilt that brings the first axis up or
    /// down turns about the second, which stays level), and a carousel's axis is the encoder's
    /// θ + 90°. The labels, steps and rotation are the same, so the same log segments alike.
    pub fn second_axis(&self) -> Self {
        let mut c = self.clone();
        for p in &mut c.positions {
            p.theta_deg = gyrocompass_core::math::wrap_360_deg(p.theta_deg + 90.0);
            p.elevation_deg = 0.0;
        }
        c.axis_offset_deg += 90.0;
        c.name = format!("{} (second axis)", self.name);
        c
    }

    /// A carousel's sensing axis from the encoder's θ, degrees (0 but for
    /// [`Cyclogram::second_axis`]).
    pub fn axis_offset_deg(&self) -> f64 {
        self.axis_offset_deg
    }

    /// Index of a label, if it is one of this cyclogram's positions.
    pub fn position_of(&self, label: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == label)
    }

    /// Total dwell time of the static steps of one cycle, s (a carousel's rotation not included:
    /// see [`Rotation::duration_s`]).
    pub fn dwell_total_s(&self) -> f64 {
        self.steps.iter().map(|s| s.dwell_s).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_cyclogram_has_eight_steps_and_six_positions() {
        let c = Cyclogram::paper();
        assert_eq!(c.steps.len(), 8);
        assert_eq!(c.labels, ["U1", "U2", "U3", "U4", "U5", "U6"]);
        let repeats: Vec<_> = c.steps.iter().map(|s| s.repeat).collect();
        assert_eq!(
            repeats,
            [false, false, false, false, true, false, false, true]
        );
        assert_eq!(c.dwell_total_s(), 960.0);
        assert_eq!(c.positions[4].elevation_deg, 90.0);
    }

    #[test]
    fn round_trips_through_toml() {
        let mut c = Cyclogram::paper();
        c.steps[2].dwell_s = 60.0;
        let again = Cyclogram::from_toml_str(&c.to_toml(), "test").unwrap();
        assert_eq!(again, c);
    }

    #[test]
    fn carousel_parses_round_trips_and_checks_its_rate() {
        let text = "name = \"c\"\ndwell_s = 60\nrotation = { rate_dps = 6.0, start_deg = 10, revolutions = 3 }\n";
        let c = Cyclogram::from_toml_str(text, "c.toml").unwrap();
        let r = c.rotation().unwrap();
        assert_eq!((r.rate_dps, r.start_deg, r.revolutions), (6.0, 10.0, 3));
        assert_eq!(r.label, "ROT");
        assert_eq!(r.period_s(), 60.0);
        assert_eq!(r.duration_s(), 180.0);
        assert_eq!(r.theta_deg_at(15.0), 100.0);
        assert!(c.steps().is_empty() && c.is_carousel());
        assert_eq!(Cyclogram::from_toml_str(&c.to_toml(), "again").unwrap(), c);
        let err =
            Cyclogram::from_toml_str("dwell_s = 60\nrotation = { rate_dps = 0.0 }\n", "c.toml")
                .unwrap_err();
        assert!(
            err.to_string()
                .starts_with("c.toml: rotation.rate_dps: must be"),
            "{err}"
        );
        let err = Cyclogram::from_toml_str(
            "dwell_s = 60\nrotation = { rate_dps = 1.0, revolution = 2 }\n",
            "c.toml",
        )
        .unwrap_err();
        assert!(
            err.to_string().contains("unknown field `revolution`"),
            "{err}"
        );
        let err = Cyclogram::from_toml_str("dwell_s = 60\n", "c.toml").unwrap_err();
        assert_eq!(err.to_string(), "c.toml: sequence: is empty");
    }

    #[test]
    fn undefined_label_names_the_step() {
        let err = Cyclogram::from_toml_str(
            "dwell_s = 60\nsequence = [\"A\", \"B\"]\n[positions]\nA = { theta_deg = 0 }\n",
            "x.toml",
        )
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            "x.toml: sequence[1]: label \"B\" is not defined under [positions]"
        );
    }
}
