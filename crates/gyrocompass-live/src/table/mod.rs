//! Indexing tables behind one trait in the shape of embedded-hal: an associated error type
//! whose [`Error::kind`] maps to the small, `#[non_exhaustive]` [`ErrorKind`], so the runner
//! handles every driver's failures the same way and the simulator, GRBL and the manual table are
//! interchangeable. A new driver (Thorlabs APT for a K10CR1, Newport SMC100) is one file that
//! implements [`Table`].
//!
//! The protocol of a step: [`Table::move_to`] starts the move and returns; [`Table::poll`]
//! reports the reading and whether the table is in position (non-blocking, so the runner keeps
//! reading the gyro while the table moves); [`wait_in_position`] polls until then;
//! [`Table::stop`] halts it.

pub mod grbl;
pub mod grbl_codes;
pub mod manual;
pub mod motion;
pub mod sim;

use crate::clock::Clock;

/// What kind of failure a table error is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum ErrorKind {
    /// The table did not reach the position in time.
    Timeout,
    /// The controller is in an alarm state (limit switch, lost position).
    Alarm,
    /// The controller rejected a command.
    Rejected,
    /// The link to the controller failed or closed.
    Link,
    /// The controller said something the driver does not understand, or reset itself.
    Protocol,
    /// The operator ended the move (manual table: end of input).
    Aborted,
    /// Anything else.
    Other,
}

/// A table driver's error.
pub trait Error: std::error::Error + Send + Sync + 'static {
    /// The kind of failure.
    fn kind(&self) -> ErrorKind;
}

/// A table pose in degrees: θ clockwise from U1, elevation +90 axis up.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Pose {
    /// Table azimuth θ, degrees.
    pub azimuth_deg: f64,
    /// Elevation, degrees.
    pub elevation_deg: f64,
}

impl Pose {
    /// A pose from named angles.
    pub fn new(azimuth_deg: f64, elevation_deg: f64) -> Self {
        Self {
            azimuth_deg,
            elevation_deg,
        }
    }
}

/// What [`Table::poll`] reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Status {
    /// The table's reading, when it has one (a manual table does not).
    pub pose: Option<Pose>,
    /// True once the last commanded move is complete and the table is within tolerance.
    pub in_position: bool,
}

/// An indexing table.
pub trait Table {
    /// The driver's error.
    type Error: Error;

    /// Starts a move to θ = `azimuth_deg`, elevation `elevation_deg` and returns.
    ///
    /// # Errors
    /// The controller refused the move or the link failed.
    fn move_to(&mut self, azimuth_deg: f64, elevation_deg: f64) -> Result<(), Self::Error>;

    /// The table's state now (never blocks for long: at most one exchange with a controller).
    ///
    /// # Errors
    /// An alarm, a rejected command or a link failure.
    fn poll(&mut self) -> Result<Status, Self::Error>;

    /// Halts any motion (GRBL: feed hold).
    ///
    /// # Errors
    /// The link failed.
    fn stop(&mut self) -> Result<(), Self::Error>;

    /// A name for messages and the journal.
    fn name(&self) -> &str;

    /// A timeout error for this driver, used by [`wait_in_position`].
    fn timeout_error(&self, waited_s: f64) -> Self::Error;
}

/// Polls `table` every `period_s` of clock time until it is in position, for at most
/// `timeout_s`.
///
/// # Errors
/// The table's error, or its timeout error.
pub fn wait_in_position<T: Table + ?Sized>(
    table: &mut T,
    clock: &dyn Clock,
    period_s: f64,
    timeout_s: f64,
) -> Result<Option<Pose>, T::Error> {
    let start = clock.now_s();
    loop {
        let status = table.poll()?;
        if status.in_position {
            return Ok(status.pose);
        }
        let waited = clock.now_s() - start;
        if waited > timeout_s {
            return Err(table.timeout_error(waited));
        }
        clock.sleep_s(period_s);
    }
}
