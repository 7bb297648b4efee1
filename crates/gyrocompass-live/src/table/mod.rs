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
//!
//! A carousel (continuous rotation): [`Table::ramp_deg`] says how far the table turns while it
//! spins up to a rate (and while it stops from it); [`Table::turn_to`] starts a turn of the
//! azimuth axis to an angle (not wrapped) at a rate, its ramps inside the travel; [`Table::poll`]
//! reports the angle while it turns and `in_position` once it stands at the end. The angle of a
//! sample is [`Table::azimuth_at`] when the driver knows the table's motion exactly (the
//! simulated table), else an [`AzimuthTrack`] of the polled readings (GRBL's status reports).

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
    /// True when this poll read the table anew (a GRBL status report arrived), false when
    /// `pose` is an earlier reading.
    pub fresh: bool,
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

    /// How far the azimuth axis turns while it spins up from rest to `rate_dps` (and while it
    /// stops from that rate), degrees.
    ///
    /// # Errors
    /// The table cannot turn continuously (manual), the rate is beyond the controller's limit,
    /// or its settings could not be read.
    fn ramp_deg(&mut self, rate_dps: f64) -> Result<f64, Self::Error>;

    /// Starts a continuous turn of the azimuth axis from where it stands to `to_azimuth_deg`
    /// (not wrapped: the sign of the change is the direction) at `rate_dps`, spinning up and
    /// stopping inside the travel ([`Table::ramp_deg`] each), and returns; [`Table::poll`] then
    /// reports the angle (not wrapped) and `in_position` at the end.
    ///
    /// # Errors
    /// The controller refused the turn, or the table cannot turn (manual).
    fn turn_to(&mut self, to_azimuth_deg: f64, rate_dps: f64) -> Result<(), Self::Error>;

    /// The azimuth at clock time `t_s`, degrees (not wrapped), when the driver knows the motion
    /// exactly (the simulated table); `None` (the default): the runner tracks the polled
    /// readings ([`AzimuthTrack`]).
    fn azimuth_at(&self, _t_s: f64) -> Option<f64> {
        None
    }
}

/// The azimuth of a turning table between its readings: each fresh reading at the rate is
/// stamped with the clock time half-way between the poll's start and end (the report is made
/// somewhere in that exchange), and the angle at any time is read off the least-squares line
/// through the turn's readings so far (a sample's row is written as it arrives, before the next
/// reading: the line is extrapolated by at most one reading period). At a constant rate the line
/// is exact but for the readings' own errors, the stamp's (half the exchange, a few ms over USB
/// serial, times the rate) and the controller's rounding (GRBL: 0.001°); over k readings its
/// offset carries 1/√k of one reading's error and its slope less, so the rows' angles settle as
/// the turn goes on.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AzimuthTrack {
    origin: Option<(f64, f64)>,
    n: f64,
    sum_u: f64,
    sum_v: f64,
    sum_uu: f64,
    sum_uv: f64,
}

impl AzimuthTrack {
    /// Forgets the readings (a new turn).
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// A reading `azimuth_deg` (not wrapped) at clock time `t_s`.
    pub fn push(&mut self, t_s: f64, azimuth_deg: f64) {
        let (t0, a0) = *self.origin.get_or_insert((t_s, azimuth_deg));
        let (u, v) = (t_s - t0, azimuth_deg - a0);
        self.n += 1.0;
        self.sum_u += u;
        self.sum_v += v;
        self.sum_uu += u * u;
        self.sum_uv += u * v;
    }

    /// Readings so far.
    pub fn readings(&self) -> usize {
        self.n as usize
    }

    /// The line's rate, °/s (`None` before two readings at different times).
    pub fn rate_dps(&self) -> Option<f64> {
        let d = self.n * self.sum_uu - self.sum_u * self.sum_u;
        (self.n >= 2.0 && d > 0.0).then(|| (self.n * self.sum_uv - self.sum_u * self.sum_v) / d)
    }

    /// The azimuth at `t_s` on the line (`None` before two readings at different times).
    pub fn at(&self, t_s: f64) -> Option<f64> {
        let rate = self.rate_dps()?;
        let (t0, a0) = self.origin?;
        let (mean_u, mean_v) = (self.sum_u / self.n, self.sum_v / self.n);
        Some(a0 + mean_v + rate * (t_s - t0 - mean_u))
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_track_is_the_least_squares_line_of_its_readings() {
        let mut t = AzimuthTrack::default();
        assert_eq!(t.at(1.0), None);
        t.push(10.0, 100.0);
        assert_eq!(t.at(11.0), None);
        t.push(10.2, 101.2);
        // Two readings: the line through them, 6 °/s; 0.3 s after the last, 1.8° further.
        assert!((t.at(10.5).unwrap() - 103.0).abs() < 1e-12);
        assert!((t.at(10.1).unwrap() - 100.6).abs() < 1e-12);
        // A third reading 0.3° off the line at 10.4 (103.0 + 0.3 = 102.7 + 0.6): by hand, the
        // fit of (0, 0), (0.2, 1.2), (0.4, 2.7) has slope Σ(u − ū)(v − v̄)/Σ(u − ū)² =
        // (−0.2·−1.3 + 0.2·1.4)/0.08 = 6.75 and mean (0.2, 1.3).
        t.push(10.4, 102.7);
        assert_eq!(t.readings(), 3);
        assert!((t.rate_dps().unwrap() - 6.75).abs() < 1e-9);
        assert!((t.at(10.6).unwrap() - (101.3 + 6.75 * 0.4)).abs() < 1e-9);
        t.clear();
        assert_eq!(t.at(10.5), None);
    }
}
