//! # gyrocompass-core
//!
//! The numerics of a scanning single-axis analytical gyrocompass, `#![no_std]` and
//! allocation-free: units, the Earth-rate model, the axis geometry of an indexing table, the
//! reduction of a dwell to one value, the estimators of true azimuth and latitude (the closed forms
//! of Zamorskyi et al. 2022 and a general weighted least squares), their error propagation, and
//! streaming statistics over cycles.
//!
//! Conventions (see `docs/method.md` §2): the *table frame* has x along the sensitive axis in the starting
//! position U1, y 90° clockwise of x (seen from above), z up. Angles are radians and rates rad/s
//! inside, unless a name says otherwise (`_deg`, `_dph`); the interfaces of the other crates use
//! degrees and °/h.
//!
//! ```
//! use gyrocompass_core::earth::{site_projection_dph, Site, SiteDeg};
//! use gyrocompass_core::estimate::paper::{self, PaperRates};
//! use gyrocompass_core::geometry::Axis;
//!
//! // A noise-free gyro with bias -38 °/h and scale 1.02 at 50.429° N, axis U1 at 18.887°.
//! let site = Site::from_deg(SiteDeg {
//!     latitude_deg: 50.429,
//!     azimuth_deg: 18.887,
//! });
//! let u = |axis: Axis| -38.0 + 1.02 * site_projection_dph(&site, &axis);
//! let rates = PaperRates {
//!     u1_dph: u(Axis::horizontal_deg(0.0)),
//!     u2_dph: u(Axis::horizontal_deg(90.0)),
//!     u3_dph: u(Axis::horizontal_deg(180.0)),
//!     u4_dph: u(Axis::horizontal_deg(270.0)),
//!     u5_dph: Some(u(Axis::up())),
//!     u6_dph: Some(u(Axis::down())),
//! };
//! let sol = paper::solve(&rates, None).unwrap();
//! assert!((sol.azimuth_deg() - 18.887).abs() < 1e-9);
//! assert!((sol.latitude_deg().unwrap() - 50.429).abs() < 1e-9);
//! ```
//!
//! # Features
//! - `std` (default): `std::error::Error` impls; hardware square root.
//! - `alloc`: reserved for allocating conveniences; nothing in the core needs it.
//! - `libm`: accepted for compatibility; transcendental functions always come from the pure-Rust
//!   `libm` crate, so results are bit-identical on every machine.
//! - `serde`: `Serialize`/`Deserialize` for the plain data types.
//!
//! # References
//! - A. Zamorskyi, S. Holovach, V. Strokach, "Determination of true azimuth and latitude by a
//!   single-axis Coriolis vibratory gyroscope", *Mechanics of Gyroscopic Systems*, 2022,
//!   doi:10.20535/0203-3771442022284633 (eqs. 2, 3, 10–12 are cited by number in this crate).
//! - IEEE Std 1431-2004 (CVG test procedures), IEEE Std 952-2020 (FOG, Allan variance annex).
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

#[cfg(feature = "std")]
extern crate std;

pub mod earth;
pub mod error;
pub mod estimate;
pub mod geometry;
pub mod math;
pub mod reduction;
pub mod stats;
pub mod text;
pub mod tilt;
pub mod units;

pub use error::CoreError;
